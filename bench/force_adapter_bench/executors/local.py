"""`LocalExecutor`: the stages on this machine, ``jobs`` at a time, one thread (and subprocess) each."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait

from ..layout import Layout
from ..plan import Plan
from ..processes import ProcessRunner
from ..stages import Stage
from ..work import StageContext, run_stage
from .base import Executor


class LocalExecutor(Executor):
    def __init__(self, jobs: int, runner: ProcessRunner, work: Callable[[StageContext, Stage], None] = run_stage):
        if jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {jobs}")
        self.capacity, self.runner, self.work = jobs, runner, work
        self._pool: ThreadPoolExecutor | None = None
        self._context: StageContext | None = None

    def start(self, plan: Plan, layout: Layout) -> None:
        self._context = StageContext(plan, layout, self.runner)
        self._pool = ThreadPoolExecutor(max_workers=self.capacity)

    def submit(self, stage: Stage) -> Future:
        assert self._pool is not None and self._context is not None, "start() first"
        return self._pool.submit(self._timed, stage)

    def _timed(self, stage: Stage) -> float:
        start = time.perf_counter()
        self.work(self._context, stage)
        return time.perf_counter() - start

    def collect(self, running: Sequence[Future]) -> list[tuple[Future, float | BaseException]]:
        finished, _ = wait(running, return_when=FIRST_COMPLETED)
        return [(future, future.exception() or future.result()) for future in finished]

    def interrupt(self, running: Sequence[Future]) -> None:
        self.runner.interrupt()
        wait(running)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
