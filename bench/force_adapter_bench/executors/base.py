"""The executor interface: a graph's stages, each run after the stages it needs, somewhere.

`Executor.run` owns the order (a stage starts once everything it needs is done, in the graph's order
of preference), the progress bars and what a failure or Ctrl-C does: a stage whose work raises stops
the run after the stages already running have finished; an interrupt stops the running stages (each
leaves what it finished: checkpoints, datasets) and marks nothing finished that did not finish. A
subclass says only how one stage is started, how finished ones are collected, and how running ones
are interrupted: a SLURM executor would be one more such class.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Hashable, Sequence

from tqdm import tqdm

from ..layout import Layout
from ..plan import Plan
from ..processes import StageFailed
from ..stages import Stage, StageId

Handle = Hashable  # what `submit` returns for one running stage


class Executor(ABC):
    capacity: int | None = None  # stages running at once; None: every ready one (the engine queues them)

    @abstractmethod
    def start(self, plan: Plan, layout: Layout) -> None:
        """Get ready to run ``plan``'s stages in ``layout``'s folders (connect, check what they need)."""

    @abstractmethod
    def submit(self, stage: Stage) -> Handle:
        """Start ``stage``'s work; returns at once."""

    @abstractmethod
    def collect(self, running: Sequence[Handle]) -> list[tuple[Handle, float | BaseException]]:
        """Wait until at least one of ``running`` has ended; each ended one with its wall seconds or error."""

    @abstractmethod
    def interrupt(self, running: Sequence[Handle]) -> None:
        """Stop the running stages as Ctrl-C would, and wait for them to have stopped."""

    def close(self) -> None:
        """Give back what `start` took."""

    def run(self, stages: Sequence[Stage], plan: Plan, layout: Layout, progress: bool = True) -> dict[str, float]:
        """Run every stage with work after the stages it needs; returns wall seconds per stage run."""
        known = {stage.id for stage in stages}
        for stage in stages:
            if missing := [str(n) for n in stage.needs if n not in known]:
                raise ValueError(f"stage {stage.name} needs unknown stages {missing}")
        bars = _progress_bars(stages, progress)
        self.start(plan, layout)
        try:
            return self._schedule(list(stages), bars)
        finally:
            for bar in bars.values():
                bar.close()
            self.close()

    def _schedule(self, pending: list[Stage], bars: dict[str, tqdm]) -> dict[str, float]:
        done: set[StageId] = set()
        walls: dict[str, float] = {}
        running: dict[Handle, Stage] = {}
        failure: BaseException | None = None
        try:
            while pending or running:
                for stage in [s for s in pending if failure is None and all(n in done for n in s.needs)]:
                    if stage.has_work and self.capacity is not None and len(running) >= self.capacity:
                        break
                    pending.remove(stage)
                    if stage.has_work:
                        running[self.submit(stage)] = stage
                    else:
                        done.add(stage.id)
                        bars[stage.kind].update(1)
                if not running:
                    if failure is not None or not any(all(n in done for n in s.needs) for s in pending):
                        break
                    continue
                for handle, outcome in self.collect(list(running)):
                    stage = running.pop(handle)
                    if isinstance(outcome, BaseException):
                        failure = failure or outcome
                        continue
                    walls[stage.name] = outcome
                    done.add(stage.id)
                    bars[stage.kind].update(1)
        except KeyboardInterrupt:
            self.interrupt(list(running))
            raise
        if failure is not None:
            raise failure
        if pending:
            raise StageFailed(f"stages never became ready: {[s.name for s in pending]}")
        return walls


def _progress_bars(stages: Sequence[Stage], progress: bool) -> dict[str, tqdm]:
    kinds = list(dict.fromkeys(stage.kind for stage in stages))
    return {
        kind: tqdm(total=sum(s.kind == kind for s in stages), desc=f"{kind:>9}", disable=not progress, position=i,
                   bar_format="{desc}: {n_fmt}/{total_fmt} stages |{bar:20}| {elapsed}")
        for i, kind in enumerate(kinds)
    }  # fmt: skip
