"""Run a graph of stages, ``jobs`` at a time, with a progress bar per kind of stage.

A stage is a name (``kind/...``), the stages it needs, and a function that does the work (usually
one subprocess whose output goes to the stage's log). A stage whose work raises stops the run
after the stages already running have finished; Ctrl-C interrupts the running subprocesses (each
leaves what it finished: checkpoints, datasets) and marks nothing finished that did not finish.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm


@dataclass
class Stage:
    name: str
    work: Callable[[], None] | None  # None: finished, or no unfinished cell needs it
    needs: tuple[str, ...] = ()

    @property
    def has_work(self) -> bool:
        return self.work is not None

    @property
    def kind(self) -> str:
        return self.name.split("/")[0]


class StageFailed(RuntimeError):
    pass


class Terminated(KeyboardInterrupt):
    """A SIGTERM or SIGHUP (a timeout, a closed terminal, a session that ends), taken as a Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def terminations_interrupt() -> Iterator[None]:
    """Within it, SIGTERM and SIGHUP interrupt the run as Ctrl-C does. The stages' subprocesses run in
    sessions of their own (so that one Ctrl-C is forwarded once), so a run killed by these signals left
    its lerobot-train running: it went on writing checkpoints beside the rerun's resumed training."""

    def terminate(signum: int, frame: object) -> None:
        raise Terminated(signum)

    previous = {signum: signal.signal(signum, terminate) for signum in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@dataclass
class ProcessRunner:
    """Runs the subprocesses of stages; remembers them so that Ctrl-C can interrupt them all."""

    env: dict[str, str]
    cwd: Path | None = None  # the run's output folder: whatever a tool drops in its working folder stays there
    keep_fds: tuple[int, ...] = ()  # open in every subprocess: the run's folder lock (`exclusive_use`)
    _running: set[subprocess.Popen] = field(default_factory=set)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def run(self, argv: Sequence[str], log: Path) -> None:
        """Run ``argv`` with its output appended to ``log``; raise StageFailed naming the log if it fails."""
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a") as out:
            out.write(f"$ {' '.join(argv)}\n")
            out.flush()
            # A new session: a Ctrl-C in the terminal reaches this process only, which forwards it.
            process = subprocess.Popen(
                argv,
                stdout=out,
                stderr=subprocess.STDOUT,
                env=self.env,
                cwd=self.cwd,
                start_new_session=True,
                pass_fds=self.keep_fds,
            )
            with self._lock:
                self._running.add(process)
            try:
                code = process.wait()
            finally:
                with self._lock:
                    self._running.discard(process)
        if code != 0:
            raise StageFailed(f"{Path(argv[0]).name} exited with {code}; see {log}")

    def interrupt(self) -> None:
        with self._lock:
            running = list(self._running)
        for process in running:
            process.send_signal(signal.SIGINT)
        for process in running:
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()


def run_stages(stages: list[Stage], jobs: int, runner: ProcessRunner, progress: bool = True) -> dict[str, float]:
    """Run every stage after the stages it needs, at most ``jobs`` at once; returns wall seconds per stage."""
    by_name = {stage.name: stage for stage in stages}
    for stage in stages:
        missing = [n for n in stage.needs if n not in by_name]
        if missing:
            raise ValueError(f"stage {stage.name} needs unknown stages {missing}")
    kinds = list(dict.fromkeys(stage.kind for stage in stages))
    bars = {
        kind: tqdm(
            total=sum(s.kind == kind for s in stages),
            desc=f"{kind:>9}",
            disable=not progress,
            position=i,
            bar_format="{desc}: {n_fmt}/{total_fmt} stages |{bar:20}| {elapsed}",
        )
        for i, kind in enumerate(kinds)
    }
    done: set[str] = set()
    walls: dict[str, float] = {}
    pending = list(stages)
    running: dict[Future, Stage] = {}
    failure: BaseException | None = None

    def timed(stage: Stage) -> float:
        start = time.perf_counter()
        if stage.work is not None:
            stage.work()
        return time.perf_counter() - start

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        try:
            while pending or running:
                if failure is None:
                    for stage in [s for s in pending if all(n in done for n in s.needs)]:
                        if len(running) >= jobs:
                            break
                        pending.remove(stage)
                        running[pool.submit(timed, stage)] = stage
                if not running:
                    break
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in finished:
                    stage = running.pop(future)
                    error = future.exception()
                    if error is not None:
                        failure = failure or error
                        continue
                    walls[stage.name] = future.result()
                    done.add(stage.name)
                    bars[stage.kind].update(1)
        except KeyboardInterrupt:
            runner.interrupt()
            raise
        finally:
            for bar in bars.values():
                bar.close()
    if failure is not None:
        raise failure
    if pending:
        raise StageFailed(f"stages never became ready: {[s.name for s in pending]}")
    return walls


def subprocess_env(threads: int = 1) -> dict[str, str]:
    """The environment of every subprocess: offline, ``threads`` torch threads, no PEFT version warning."""
    env = dict(os.environ)
    env.update({
        "OMP_NUM_THREADS": str(threads), "HF_HUB_OFFLINE": "1", "PYTHONUNBUFFERED": "1",
    })  # fmt: skip
    return env
