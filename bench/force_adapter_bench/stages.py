"""A plan's stages as one graph: typed identities, what each needs, its command lines, whether it has work.

    record/<task>                    forcesim-record, then the episodes' force traces (.npy) for replay
    decode/<task>                    with ``[record] decode``: force-adapter-decode-videos, the copy the
                                     trainings read (its output appears whole or not at all)
    tokenizer                        force-adapter-build-tokenizer over the recorded tasks
    windows/<task>/<policy>          force-adapter-force-windows, for a policy with a force history or
                                     a future-force head (its output appears whole or not at all)
    dagger/<task>/<run>              for a DAgger variant's run: lerobot-eval of trained run <run> on the
                                     DAgger seeds with the expert labelling every step, the labels as a
                                     dataset, merged after the training dataset
    train/<task>/<run>               lerobot-train, or lerobot-train --resume=true from its last checkpoint
                                     (none for a run trained already: a plan's ``checkpoint`` variant)
    eval/<task>/<run>/<condition>    lerobot-eval, then the cell's result file
    reference/<task>/<expert>        forcesim-expert on the cells' seeds, then the reference's result file

`stage_graph` is the one place the graph is built: the run executes it (`work`), the ownership check
compares the command lines of its stages (`definitions`) and ``stages`` lists it. Only what an
unfinished cell needs has work: a cell whose result file exists is finished (also on a fresh machine,
where the result files are all that was kept), and a training or a recording is needed only by the
unfinished cells (and stages) that need it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from . import commands
from .conditions import NOMINAL, Condition
from .layout import Layout
from .plan import Plan


@dataclass(frozen=True, order=True)
class StageId:
    """A stage's identity, printed ``kind/task/run/condition`` (as many parts as its kind has); ``run`` is a
    run, a windows stage's compared policy or a reference's expert."""

    kind: str
    task: str = ""
    run: str = ""
    condition: str = ""

    PARTS: ClassVar[dict[str, int]] = {
        "reference": 2, "record": 1, "decode": 1, "tokenizer": 0, "windows": 2, "dagger": 2, "train": 2, "eval": 3,
    }  # fmt: skip

    def __post_init__(self) -> None:
        parts = [self.task, self.run, self.condition]
        if self.kind not in self.PARTS:
            raise ValueError(f"{self.kind!r} is no kind of stage; kinds: {', '.join(self.PARTS)}")
        count = self.PARTS[self.kind]
        if not all(parts[:count]) or any(parts[count:]):
            names = ("task", "run", "condition")[:count]
            raise ValueError(f"a {self.kind} stage is named by {self.kind}/{'/'.join(f'<{n}>' for n in names)}; "
                             f"got {self}")  # fmt: skip

    def __str__(self) -> str:
        return "/".join(part for part in (self.kind, self.task, self.run, self.condition) if part)

    @classmethod
    def parse(cls, name: str) -> StageId:
        """The identity a stage's printed name gives; refuses an unknown kind or a wrong count of parts."""
        kind, *parts = name.split("/")
        if kind in cls.PARTS and len(parts) != cls.PARTS[kind]:
            raise ValueError(f"{name!r} is no stage name: a {kind} stage has {cls.PARTS[kind]} parts after its kind")
        return cls(kind, *parts)

    @property
    def cell(self) -> Condition:
        """An evaluation's condition, typed."""
        return Condition(self.condition)


@dataclass(frozen=True)
class Stage:
    """A node of the graph: plain data, so that any executor can send it where it runs."""

    id: StageId
    needs: tuple[StageId, ...]
    commands: tuple[tuple[str, ...], ...]  # the command lines that make its output (a training's resume aside)
    has_work: bool = False  # False: finished, or nothing unfinished needs it

    @property
    def name(self) -> str:
        return str(self.id)

    @property
    def kind(self) -> str:
        return self.id.kind


def finished(layout: Layout, stage: StageId) -> bool:
    """Whether ``stage``'s output is there: a cell's or reference's result file, else the stage's marker."""
    if stage.kind == "eval":
        return layout.cell_result(stage.task, stage.run, stage.condition).is_file()
    if stage.kind == "reference":
        return layout.reference_result(stage.task, stage.run).is_file()
    return layout.stage_record(stage).is_file()


def stage_graph(plan: Plan, layout: Layout, device: str) -> list[Stage]:
    """Every stage of ``plan`` in dependency order, each knowing whether it has work. References come first
    (a minute or less each, so every partial report has its reference rows), then the recordings and the
    tokenizer, then task by task each training followed by its evaluations (nominal first), which the
    executor prefers to the task's next trainings: a policy's cells land while its checkpoint exists, on a
    machine that may not outlive the run. Trainings whose nominal cell is missing go before those trained
    again only for other conditions (on a fresh machine, where the result files are all that was kept)."""
    nodes = [*_references(plan, layout), *_recordings(plan, layout)]
    for task in plan.tasks:
        nodes += _task_trainings(plan, layout, device, task)
    return _with_work(nodes, layout)


Node = tuple[StageId, tuple[StageId, ...], tuple[list[str], ...]]


def _references(plan: Plan, layout: Layout) -> list[Node]:
    return [(StageId("reference", task, expert), (), (commands.reference_argv(plan, layout, task, expert),))
            for task in plan.tasks for expert in commands.REFERENCES]  # fmt: skip


def _recordings(plan: Plan, layout: Layout) -> list[Node]:
    records = tuple(StageId("record", task) for task in plan.tasks)
    nodes: list[Node] = [(record, (), (commands.record_argv(plan, layout, record.task),)) for record in records]
    if plan.record.decode:
        nodes += [(StageId("decode", r.task), (r,), (commands.decode_argv(plan, layout, r.task),)) for r in records]
    return [*nodes, (StageId("tokenizer"), records, (commands.tokenizer_argv(plan, layout),))]


def training_source(plan: Plan, task: str) -> StageId:
    """The stage whose dataset a task's trainings read: its recording, or the recording's decoded copy."""
    return StageId("decode" if plan.record.decode else "record", task)


def _task_trainings(plan: Plan, layout: Layout, device: str, task: str) -> list[Node]:
    """A task's DAgger rounds, force windows, trainings and evaluations, in the order the executor prefers."""
    source, tokenizer, nodes, windowed = training_source(plan, task), StageId("tokenizer"), [], set()
    # checkpoints trained already first (their cells need nothing); DAgger rounds last (each needs its base run)
    order = lambda r: (plan.pretrained(r) is None, plan.dagger_base(r) is not None,
                       layout.cell_result(task, r, NOMINAL).is_file())  # fmt: skip
    for run in sorted(plan.runs, key=order):
        needs = (source, tokenizer)
        base, policy = plan.dagger_base(run), plan.policy_of(run)
        if plan.pretrained(run) is not None:  # trained already: evaluated only
            nodes += _evaluations(plan, layout, device, task, run, ())
            continue
        if base is not None:
            dagger = StageId("dagger", task, base)
            nodes.append((dagger, (StageId("train", task, base), source), (
                commands.label_argv(plan, layout, task, base, device),
                commands.labelled_dataset_argv(plan, layout, task, base), commands.merge_argv(plan, layout, task, base),
            )))  # fmt: skip
            needs = (dagger, tokenizer)
        elif plan.force_windows(run) != (1, 0):  # one dataset with windows for all of a policy's runs
            windows = StageId("windows", task, policy)
            if policy not in windowed:
                windowed.add(policy)
                nodes.append((windows, (source,), (commands.windows_argv(plan, layout, task, policy),)))
            needs += (windows,)
        train = StageId("train", task, run)
        nodes.append((train, needs, (commands.train_argv(plan, layout, task, run, device),)))
        nodes += _evaluations(plan, layout, device, task, run, (train,))
    return nodes


def _evaluations(
    plan: Plan, layout: Layout, device: str, task: str, run: str, trained: tuple[StageId, ...]
) -> list[Node]:
    """A run's evaluations, each needing its training (none for a checkpoint trained already) and, to replay
    recorded force, the recording."""
    nodes: list[Node] = []
    for condition in plan.conditions(task, run):
        replay = (StageId("record", task),) if condition.spec.needs_recording else ()
        argv = commands.eval_argv(plan, layout, task, run, condition, device)
        nodes.append((StageId("eval", task, run, condition), (*trained, *replay), (argv,)))
    return nodes


def _with_work(nodes: list[Node], layout: Layout) -> list[Stage]:
    """The stages, each with work if its output is missing and it is a cell or reference (what the run is
    for) or something with work needs it."""
    needed: set[StageId] = set()
    working: set[StageId] = set()
    for stage, needs, _ in reversed(nodes):  # dependants come after what they need
        if (stage in needed or stage.kind in ("eval", "reference")) and not finished(layout, stage):
            working.add(stage)
            needed.update(needs)
    return [Stage(stage, needs, tuple(map(tuple, argvs)), stage in working) for stage, needs, argvs in nodes]


def definitions(stages: list[Stage]) -> dict[StageId, tuple[str, ...]]:
    """Every stage -> the command lines that make its output, those of what it needs (and so on) first, each
    once: what two plans must agree on for a finished stage to be the same under both."""
    found: dict[StageId, tuple[str, ...]] = {}
    for stage in stages:  # in dependency order
        lines = [line for need in stage.needs for line in found[need]] + [" ".join(argv) for argv in stage.commands]
        found[stage.id] = tuple(dict.fromkeys(lines))
    return found
