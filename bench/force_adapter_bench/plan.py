"""The plan: what one benchmark run records, trains and evaluates (read from a TOML file by `plan_file`).

A plan names the tasks, the policies to compare (``fusions``: each a ``--policy.force_adapter.fusion``
or a named ``[variants.<name>]`` table: a fusion with more ``--policy.force_adapter.*`` options, such
as a force history, and ``--policy.*`` fields of its own, such as a wider expert, or a DAgger round of
another compared policy: ``dagger_of``), the image size, how
many expert episodes to record, the training (steps, batch, how many training seeds, the policy's size
and optimizer fields as ``--policy.<name>``) and the evaluation (episodes, which seed range, which extra
conditions). Each compared policy is trained once per training seed: its *runs*, named after the policy
(the first seed) and ``<policy>_seed<seed>`` (the others); cells and folders are a run's.
Seeds come in three disjoint ranges: recording's, validation's (where a recipe is chosen) and
evaluation's (where a claim is measured, once the recipe is fixed); ``[eval] split`` says which of the
last two a plan's cells meet. ``[eval] curve`` also evaluates earlier checkpoints (a learning curve),
``[eval] action_steps`` the last one replanning after other counts of actions, and ``[eval.faults]`` each
force-reading policy under sensor faults (a robustness sweep). ``vocabulary`` names more tasks whose
instructions the tokenizer learns, so that plans with different tasks train on the same token ids and
their shared cells are the same runs. A DAgger variant (``dagger_of = "<policy>"``) is that policy
trained again, with the same settings and seed, on the recording plus ``[dagger] episodes`` episodes of
the trained policy's own, each step labelled by the task's force-guided expert (on seeds of a fourth
range, ``[dagger] seed``). ``[published]`` holds a paper's own success rates for some of the
compared policies, which the report shows beside the plan's (they change nothing the plan computes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot_env_forcesim.tasks import TASKS

from force_adapter.fusions import FUSIONS

NOMINAL, FORCE_ZERO, FORCE_REPLAY, NOISY_SENSOR = "nominal", "force_zero", "force_replay", "noisy_sensor"
VARIANT_PREFIX = "variant_"
VALIDATION, EVALUATION = "validation", "evaluation"
RECORDING = "recording"  # the seeds a recording may use, beside the two splits
STEP_PREFIX = "step_"  # step_<n>: the nominal condition evaluated with the checkpoint of training step n (eval.curve)
FAULT_PREFIX = "fault_"  # fault_<name>_<severity>: the nominal scene under one sensor fault (eval.faults)
ACTIONS_PREFIX = "actions_"  # actions_<k>: the nominal condition replanning after k actions (eval.action_steps)
SEED_SUFFIX = "_seed"  # a run of a later training seed: <policy>_seed<seed>


@dataclass(frozen=True)
class RecordPlan:
    episodes: int = 50
    seed: int = 0  # attempt k uses seed + k, at most 3 x episodes attempts (forcesim-record's cap)
    decode: bool = False  # train on a copy with the videos decoded into images (same samples, faster loading)


@dataclass(frozen=True)
class TrainPlan:
    steps: int = 4000
    batch_size: int = 16
    save_freq: int = 500
    log_freq: int = 100
    seed: int = 1000
    seeds: int = 1  # training seeds per compared policy: seed, seed + 1, ...
    policy: dict[str, Any] = field(default_factory=dict)  # --policy.<name>=<value>


@dataclass(frozen=True)
class DaggerPlan:
    """The labelled episodes of a DAgger variant's round: how many, on which seeds."""

    episodes: int = 100  # episodes of the trained policy labelled by the expert, per run
    seed: int = 200_000  # labelled episode i uses seed + i; disjoint from every other range

    @property
    def seeds(self) -> list[int]:
        return list(range(self.seed, self.seed + self.episodes))


@dataclass(frozen=True)
class EvalPlan:
    episodes: int = 50
    batch_size: int = 10
    split: str = EVALUATION  # the seeds the cells meet: "evaluation" (from seed) or "validation" (validation_seed)
    seed: int = 100_000  # evaluation episode i uses seed + i
    validation_seed: int = 50_000  # validation episode i uses validation_seed + i; must end before seed
    sensitivity: bool = True  # force zeroed / replaced by another episode's, for policies that read it
    generalization: bool = False  # every non-default variant of each task
    noisy_sensor: dict[str, float] = field(default_factory=dict)  # --env.sensor.<name>=<value>; empty: skipped
    curve: list[int] = field(default_factory=list)  # earlier checkpoints' steps also evaluated: a learning curve
    # actions executed per chunk besides the training's n_action_steps, each also evaluated (the same checkpoint)
    action_steps: list[int] = field(default_factory=list)
    # a robustness sweep: fault name -> its severities, mildest first, each --env.sensor.<name>=<value> options
    faults: dict[str, list[dict[str, float]]] = field(default_factory=dict)

    def fault_conditions(self) -> dict[str, dict[str, float]]:
        """fault_<name>_<k> -> the sensor options of severity k (from 1) of each fault, in the plan's order."""
        return {
            f"{FAULT_PREFIX}{name}_{k}": options
            for name, severities in self.faults.items()
            for k, options in enumerate(severities, 1)
        }

    @property
    def first_seed(self) -> int:
        """The seed of the cells' first episode, in the plan's split."""
        return self.validation_seed if self.split == VALIDATION else self.seed

    @property
    def seeds(self) -> list[int]:
        """Every episode's seed, in the plan's split."""
        return list(range(self.first_seed, self.first_seed + self.episodes))


@dataclass(frozen=True)
class Variant:
    """A compared policy beyond a bare fusion: the fusion, more ``ForceAdapterConfig`` options and policy
    fields of its own (over ``[train.policy]``'s)."""

    fusion: str
    force_adapter: dict[str, Any] = field(default_factory=dict)  # --policy.force_adapter.<name>=<value>
    policy: dict[str, Any] = field(default_factory=dict)  # --policy.<name>=<value>, over [train.policy]
    # a DAgger round: the compared policy whose settings this one takes and whose trained runs' episodes,
    # labelled by the expert, join the recording it trains on
    dagger_of: str = ""


@dataclass(frozen=True)
class Published:
    """Success rates a paper reports for compared policies of the plan, to show beside the plan's own."""

    source: str  # where they come from (paper, table, set-up)
    success: dict[str, dict[str, float]]  # task -> compared policy -> success rate in [0, 1]


@dataclass(frozen=True)
class Plan:
    name: str
    tasks: tuple[str, ...]
    fusions: tuple[str, ...]  # fusion names, or names of `variants`
    variants: dict[str, Variant] = field(default_factory=dict)
    vocabulary: tuple[str, ...] = ()  # more tasks whose instructions the tokenizer knows
    policy_type: str = "pi0_force"
    image_size: int = 64
    wrist_camera: str = "legacy"  # the simulator's wrist camera (`scene.WRIST_CAMERAS`): "tool" sees the tool's tip
    record: RecordPlan = field(default_factory=RecordPlan)
    train: TrainPlan = field(default_factory=TrainPlan)
    eval: EvalPlan = field(default_factory=EvalPlan)
    dagger: DaggerPlan = field(default_factory=DaggerPlan)
    published: Published | None = field(default=None, compare=False, repr=False)  # changes nothing the plan computes
    # (policy, baseline) pairs the plan is run to test, on each task's nominal cells: the report's primary
    # comparisons, corrected for their number; every other comparison it shows is exploratory
    primary: tuple[tuple[str, str], ...] = field(default=(), compare=False, repr=False)
    source: str = field(default="", compare=False, repr=False)  # the TOML text

    @property
    def vocabulary_tasks(self) -> tuple[str, ...]:
        """Every task whose instruction the tokenizer learns: the plan's own, then ``vocabulary``'s others."""
        return self.tasks + tuple(task for task in self.vocabulary if task not in self.tasks)

    def runs_of(self, policy: str) -> tuple[str, ...]:
        """A compared policy's runs, one per training seed: the policy's name, then ``<policy>_seed<seed>``."""
        later = range(self.train.seed + 1, self.train.seed + self.train.seeds)
        return (policy, *(f"{policy}{SEED_SUFFIX}{seed}" for seed in later))

    @property
    def runs(self) -> tuple[str, ...]:
        """Every run of every compared policy, policy by policy."""
        return tuple(run for policy in self.fusions for run in self.runs_of(policy))

    def policy_of(self, name: str) -> str:
        """The compared policy of a run (or of a compared policy: itself)."""
        if name in self.fusions:
            return name
        policy = name.rpartition(SEED_SUFFIX)[0]
        if policy in self.fusions and name in self.runs_of(policy):
            return policy
        raise KeyError(f"{name!r} is no compared policy or run of plan {self.name!r}; runs: {list(self.runs)}")

    def train_seed_of(self, run: str) -> int:
        """The ``lerobot-train --seed`` of a run."""
        return self.train.seed + self.runs_of(self.policy_of(run)).index(run)

    def dagger_base(self, run: str) -> str | None:
        """For a run of a DAgger variant, the run of the same training seed whose episodes the expert
        labels (its ``dagger_of`` policy's); None for any other run."""
        policy = self.policy_of(run)
        base = self.variants[policy].dagger_of if policy in self.variants else ""
        return self.runs_of(base)[self.runs_of(policy).index(run)] if base else None

    def fusion_of(self, name: str) -> str:
        """The ``--policy.force_adapter.fusion`` of a compared policy or run (a fusion, or a variant's)."""
        policy = self.policy_of(name)
        return self.variants[policy].fusion if policy in self.variants else policy

    def reads_force(self, name: str) -> bool:
        """Whether a compared policy or run gets the force's information: its fusion reads the force and the
        reading is not held constant (a capacity control's ``constant_force``)."""
        constant = self.adapter_options(name).get("constant_force", False)
        return FUSIONS[self.fusion_of(name)].reads_force and not constant

    def has_fvlmoe(self, name: str) -> bool:
        """Whether a compared policy runs FVLMoE, the paper's method."""
        return FUSIONS[self.fusion_of(name)].has_fvlmoe

    def adapter_options(self, name: str) -> dict[str, Any]:
        """Every ``--policy.force_adapter.<name>`` of a compared policy or run, its fusion included."""
        policy = self.policy_of(name)
        extra = self.variants[policy].force_adapter if policy in self.variants else {}
        return {"fusion": self.fusion_of(policy), **extra}

    def policy_fields(self, name: str) -> dict[str, Any]:
        """Every ``--policy.<name>`` of a compared policy or run besides its type and adapter: ``[train.policy]``
        with its variant's own fields over it."""
        policy = self.policy_of(name)
        return {**self.train.policy, **(self.variants[policy].policy if policy in self.variants else {})}

    def force_windows(self, name: str) -> tuple[int, int]:
        """(history, future) readings the policy trains on (``force-adapter-force-windows``); (1, 0): none."""
        options = self.adapter_options(name)
        future = self.policy_fields(name).get("chunk_size", 50) if options.get("future_force_coef", 0) > 0 else 0
        return options.get("force_history", 1), future

    def conditions(self, task: str, name: str) -> list[str]:
        """The evaluation conditions of one trained policy (a compared policy or run)."""
        conditions = [NOMINAL]
        if self.eval.sensitivity and self.reads_force(name):
            conditions += [FORCE_ZERO, FORCE_REPLAY]
        if self.eval.generalization:
            conditions += [VARIANT_PREFIX + v for v in TASKS[task].variants() if v != "default"]
        if self.eval.noisy_sensor:
            conditions.append(NOISY_SENSOR)
        if self.reads_force(name):  # a policy that gets no force information meets the faults unchanged
            conditions += list(self.eval.fault_conditions())
        conditions += [f"{ACTIONS_PREFIX}{k}" for k in self.eval.action_steps]
        return conditions + [f"{STEP_PREFIX}{step}" for step in self.eval.curve]

    def cells(self) -> list[tuple[str, str, str]]:
        """Every (task, run, condition) the plan evaluates."""
        return [(t, r, c) for t in self.tasks for r in self.runs for c in self.conditions(t, r)]
