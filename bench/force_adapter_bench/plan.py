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

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from lerobot_env_forcesim.env import MAX_IMAGE_SIZE
from lerobot_env_forcesim.scene import WRIST_CAMERAS
from lerobot_env_forcesim.sensor import SensorModel
from lerobot_env_forcesim.tasks import TASKS
from lerobot_robot_ft import ConfigError as SensorConfigError

from force_adapter.fusions import FUSIONS

from .conditions import Condition, conditions_of

VALIDATION, EVALUATION = "validation", "evaluation"
RECORDING = "recording"  # the seeds a recording may use, beside the two splits
SEED_SUFFIX = "_seed"  # a run of a later training seed: <policy>_seed<seed>
MAX_SEED = 2**32 - 1  # the largest seed numpy's and the simulator's generators take
PHYSICS_HZ, RECORDED_HZ = 500, 20  # the simulator's physics rate; the control rate recordings are made at
BENCH_FIELDS = ("type", "device", "tokenizer", "force_adapter", "force_adapter.fusion", "push_to_hub")  # it sets them

# Each part of a plan checks its own values when it is made (``__post_init__``), the plan what its parts must
# agree on, so that a mistake stops the run before hours of recording and training, not after. Every error is
# a ValueError naming the plan's key, what it must be and what it was.


def _positive(section: str, **values: int) -> None:
    for name, value in values.items():
        if value <= 0:
            raise ValueError(f"plan: {section}.{name} must be > 0, got {value}")


def _seeds_fit(name: str, seed: int, count: int) -> None:
    """``count`` seeds from ``seed`` stay below 2**32 (numpy and torch take no larger seed)."""
    if not 0 <= seed <= MAX_SEED + 1 - count:
        raise ValueError(
            f"plan: {name} must be in 0..{MAX_SEED + 1 - count} (its {count} seeds below 2**32), got {seed}"
        )


def _no_bench_fields(where: str, table: dict[str, Any]) -> None:
    for key in BENCH_FIELDS:
        if key in table:
            raise ValueError(f"plan: {where} must not set {key!r}; the benchmark sets it")


def _is_sha256(text: str) -> bool:
    return len(text) == 64 and all(c in "0123456789abcdef" for c in text)


def _overlap(first: range, second: range) -> bool:
    return first.start < second.stop and second.start < first.stop


def _check_sensor(where: str, options: dict[str, Any]) -> None:
    """Sensor options as lerobot-eval's ``--env.sensor.*`` build them, checked now rather than after the trainings."""
    if not isinstance(options, dict):
        raise ValueError(f"plan: {where} must be a dict, got {options!r}")
    sensor_fields = {f.name for f in fields(SensorModel)}
    for name, value in options.items():
        if name not in sensor_fields:
            raise ValueError(f"plan: {where} has unknown key {name!r}; SensorModel fields: {sorted(sensor_fields)}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"plan: {where}.{name} must be a float, got {value!r}")
    try:
        SensorModel(**options)
    except (ValueError, SensorConfigError) as error:
        raise ValueError(f"plan: {where}: {error}") from None


@dataclass(frozen=True)
class RecordPlan:
    episodes: int = 50
    seed: int = 0  # attempt k uses seed + k, at most 3 x episodes attempts (forcesim-record's cap)
    decode: bool = False  # train on a copy with the videos decoded into images (same samples, faster loading)

    def __post_init__(self) -> None:
        _positive("record", episodes=self.episodes)
        _seeds_fit("record.seed", self.seed, len(self.seeds))

    @property
    def seeds(self) -> range:
        """The seeds recording may use: up to 3 x episodes attempts."""
        return range(self.seed, self.seed + 3 * self.episodes)


@dataclass(frozen=True)
class TrainPlan:
    steps: int = 4000
    batch_size: int = 16
    save_freq: int = 500
    log_freq: int = 100
    seed: int = 1000
    seeds: int = 1  # training seeds per compared policy: seed, seed + 1, ...
    policy: dict[str, Any] = field(default_factory=dict)  # --policy.<name>=<value>

    def __post_init__(self) -> None:
        _positive("train", steps=self.steps, batch_size=self.batch_size, save_freq=self.save_freq,
                  log_freq=self.log_freq, seeds=self.seeds)  # fmt: skip
        _seeds_fit("train.seed", self.seed, self.seeds)
        _no_bench_fields("[train.policy]", self.policy)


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
    replayed_force: bool = True  # with sensitivity: also another recorded episode's force (False: zeroed only)
    generalization: bool = False  # every non-default variant of each task
    noisy_sensor: dict[str, float] = field(default_factory=dict)  # --env.sensor.<name>=<value>; empty: skipped
    curve: list[int] = field(default_factory=list)  # earlier checkpoints' steps also evaluated: a learning curve
    # actions executed per chunk besides the training's n_action_steps, each also evaluated (the same checkpoint)
    action_steps: list[int] = field(default_factory=list)
    # a robustness sweep: fault name -> its severities, mildest first, each --env.sensor.<name>=<value> options
    faults: dict[str, list[dict[str, float]]] = field(default_factory=dict)
    # control rates (--env.fps) besides the recordings' 20 Hz, each also evaluated (a deployment's other rate)
    control_rates: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        _positive("eval", episodes=self.episodes, batch_size=self.batch_size)
        if self.split not in (VALIDATION, EVALUATION):
            raise ValueError(f"plan: eval.split must be {VALIDATION!r} or {EVALUATION!r}, got {self.split!r}")
        _seeds_fit("eval.seed", self.seed, self.episodes)
        _seeds_fit("eval.validation_seed", self.validation_seed, self.episodes)
        validated = range(self.validation_seed, self.validation_seed + self.episodes)
        if self.split == VALIDATION and validated.stop > self.seed:
            raise ValueError(
                f"plan: validation seeds {validated.start}..{validated.stop - 1} must end before the evaluation seeds "
                f"start (eval.seed = {self.seed}); move eval.validation_seed"
            )
        _check_sensor("eval.noisy_sensor", self.noisy_sensor)
        for name, severities in self.faults.items():
            if not name.isidentifier() or not isinstance(severities, list) or not severities:
                raise ValueError(
                    f"plan: eval.faults.{name} must be an identifier naming a list of severities (tables of sensor "
                    f"options, mildest first), got {severities!r}"
                )
            for k, options in enumerate(severities, 1):
                _check_sensor(f"eval.faults.{name}[{k}]", options)
        for k in self.action_steps:
            if not isinstance(k, int) or isinstance(k, bool) or k <= 0:
                raise ValueError(f"plan: eval.action_steps must be counts of actions > 0, got {k!r}")
        if len(set(self.action_steps)) < len(self.action_steps):
            raise ValueError(f"plan: eval.action_steps must not repeat a count, got {self.action_steps}")
        if len(set(self.curve)) < len(self.curve):
            raise ValueError(f"plan: eval.curve must not repeat a step, got {self.curve}")
        for hz in self.control_rates:
            if isinstance(hz, bool) or not isinstance(hz, int) or hz <= 0 or PHYSICS_HZ % hz or hz == RECORDED_HZ:
                raise ValueError(f"plan: eval.control_rates must be rates in Hz dividing the simulator's {PHYSICS_HZ} Hz "
                                 f"physics, other than the recordings' {RECORDED_HZ}, got {hz!r}")  # fmt: skip
        if len(set(self.control_rates)) < len(self.control_rates):
            raise ValueError(f"plan: eval.control_rates must not repeat a rate, got {self.control_rates}")

    def fault_severities(self) -> dict[str, dict[str, float]]:
        """<name>_<k> (a ``fault`` condition's argument) -> the sensor options of severity k (from 1) of each
        fault, in the plan's order."""
        return {
            f"{name}_{k}": options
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
    # a policy trained already: its LeRobot ``pretrained_model`` folder (relative to the working directory, as
    # LeRobot's ``--policy.path``), evaluated and not trained, and its ``model.safetensors``' SHA-256
    checkpoint: str = ""
    sha256: str = ""


GPU_KINDS = ("train", "eval", "dagger")  # the stages that run a policy: on a GPU where --device is one


@dataclass(frozen=True)
class Resources:
    """What one stage of a kind asks a cluster's scheduler for (``[resources.<kind>]``; the Ray executor).
    Where a stage runs does not change what it computes, so these are no part of a stage's definition (but a
    training on several GPUs is another command: `commands.train_argv`). An error's arguments are the
    message and the key it is about."""

    cpus: float = 1.0
    gpus: float = 0.0  # a training above 1 runs LeRobot's multi-GPU launch (accelerate), one process a GPU
    memory_gb: float = 0.0  # 0: no reservation

    def __post_init__(self) -> None:
        for name in ("cpus", "gpus", "memory_gb"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise ValueError(f"must be a finite number >= 0, got {value!r}", name)
        if self.cpus == 0 and self.gpus == 0:
            raise ValueError("and gpus are both 0: a stage needs a CPU or a GPU", "cpus")
        if self.gpus > 1 and self.gpus != int(self.gpus):
            raise ValueError(f"must be a whole number above 1 (one process a GPU), got {self.gpus!r}", "gpus")

    @property
    def memory_bytes(self) -> int:
        return int(self.memory_gb * 2**30)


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
    resources: dict[str, Resources] = field(default_factory=dict, compare=False, repr=False)  # stage kind -> ...
    source: str = field(default="", compare=False, repr=False)  # the TOML text

    def __post_init__(self) -> None:
        self._check_names()
        self._check_comparisons()
        if not 32 <= self.image_size <= MAX_IMAGE_SIZE:
            raise ValueError(f"plan: image_size must be in 32..{MAX_IMAGE_SIZE} (the video encoder's minimum, the "
                             f"simulator's offscreen maximum), got {self.image_size}")  # fmt: skip
        if self.wrist_camera not in WRIST_CAMERAS:
            raise ValueError(f"plan: wrist_camera must be one of {sorted(WRIST_CAMERAS)}, got {self.wrist_camera!r}")
        for name, variant in self.variants.items():
            _no_bench_fields(f"[variants.{name}.policy]", variant.policy)
        self._check_seed_ranges()
        for step in self.eval.curve:
            if not isinstance(step, int) or isinstance(step, bool) or not 0 < step < self.train.steps or (
                    step % self.train.save_freq):  # fmt: skip
                raise ValueError(
                    f"plan: eval.curve steps must be checkpoints before the last (multiples of train.save_freq = "
                    f"{self.train.save_freq}, below train.steps = {self.train.steps}), got {step!r}"
                )
        self._check_dagger()
        self._check_pretrained()
        later = {run for policy in self.fusions for run in self.runs_of(policy)[1:]}
        if later & set(self.fusions):
            raise ValueError(
                f"plan: compared policies {sorted(later & set(self.fusions))} have the name of another policy's run "
                f"of a later training seed (<policy>{SEED_SUFFIX}<seed>); rename them"
            )

    def _check_names(self) -> None:
        """Names that make folders are identifiers; tasks and fusions are known, present, and not repeated."""
        for what, name in (("name", self.name), *(("variant", variant) for variant in self.variants)):
            if not name.isidentifier():
                raise ValueError(f"plan: {what} {name!r} must be an identifier (letters, digits, _): it names folders")
        if not self.tasks:
            raise ValueError("plan: tasks must name at least one task")
        for key, tasks in (("tasks", self.tasks), ("vocabulary", self.vocabulary)):
            for task in tasks:
                if task not in TASKS:
                    raise ValueError(f"plan: {key} names unknown task {task!r}; tasks: {sorted(TASKS)}")
        if not self.fusions:
            raise ValueError("plan: fusions must name at least one fusion")
        for fusion in self.fusions:
            if fusion not in FUSIONS and fusion not in self.variants:
                raise ValueError(
                    f"plan: unknown fusion {fusion!r}; fusions: {list(FUSIONS)}, variants: {sorted(self.variants)}"
                )
        if len(set(self.tasks)) < len(self.tasks) or len(set(self.fusions)) < len(self.fusions):
            raise ValueError(f"plan: tasks {list(self.tasks)} and fusions {list(self.fusions)} must not repeat")

    def _check_comparisons(self) -> None:
        """The published rates and the primary comparisons name the plan's tasks and compared policies."""
        for task, rates in (self.published.success if self.published else {}).items():
            if task not in self.tasks:
                raise ValueError(f"plan: published.success names task {task!r}, not one of tasks {list(self.tasks)}")
            unknown = sorted(set(rates) - set(self.fusions))
            if unknown:
                raise ValueError(f"plan: published.success.{task} names {unknown}, not in fusions {list(self.fusions)}")
        for policy, baseline in self.primary:
            if policy == baseline or {policy, baseline} - set(self.fusions):
                raise ValueError(
                    f"plan: primary comparison [{policy!r}, {baseline!r}] must name two of fusions {list(self.fusions)}"
                )
        if len({frozenset(pair) for pair in self.primary}) < len(self.primary):  # reversed too: one test, twice
            raise ValueError(f"plan: primary comparisons must not repeat, got {[list(pair) for pair in self.primary]}")

    def seed_ranges(self) -> dict[str, range]:
        """The episode seeds recording may use, validation's and evaluation's."""
        validated = range(self.eval.validation_seed, self.eval.validation_seed + self.eval.episodes)
        evaluated = range(self.eval.seed, self.eval.seed + self.eval.episodes)
        return {RECORDING: self.record.seeds, VALIDATION: validated, EVALUATION: evaluated}

    def _check_seed_ranges(self) -> None:
        """The seeds the cells meet are disjoint from those recording may use (and validation seeds end before
        the evaluation seeds start: `EvalPlan`)."""
        recorded, seeds = self.record.seeds, self.seed_ranges()[self.eval.split]
        key = "eval.validation_seed" if self.eval.split == VALIDATION else "eval.seed"
        if _overlap(recorded, seeds):
            raise ValueError(
                f"plan: {self.eval.split} seeds {seeds.start}..{seeds.stop - 1} overlap the seeds recording may use "
                f"({recorded.start}..{recorded.stop - 1}, up to 3 x record.episodes attempts); move {key}"
            )

    def _check_dagger(self) -> None:
        """A DAgger variant's base is a compared policy (its runs are trained), reads no force windows (the
        labelled episodes carry none), and its labelled seeds meet no recording, validation or evaluation."""
        rounds = {name: v.dagger_of for name, v in self.variants.items() if v.dagger_of and name in self.fusions}
        if not rounds:
            return
        for name, base in rounds.items():
            if base not in self.fusions:
                raise ValueError(
                    f"plan: [variants.{name}] is a DAgger round of {base!r}, which is not one of fusions "
                    f"{list(self.fusions)}: its runs must be trained to label their episodes"
                )
            if self.force_windows(base) != (1, 0):
                raise ValueError(
                    f"plan: [variants.{name}]: {base!r} trains on force windows {self.force_windows(base)}, which "
                    "labelled episodes do not carry; a DAgger round needs a policy of single readings"
                )
        dagger = self.dagger
        if dagger.episodes <= 0 or not 0 <= dagger.seed <= MAX_SEED + 1 - dagger.episodes:
            raise ValueError(f"plan: dagger.episodes must be > 0 and its seeds in 0..{MAX_SEED}, got "
                             f"{dagger.episodes} and dagger.seed = {dagger.seed}")  # fmt: skip
        labelled = range(dagger.seed, dagger.seed + dagger.episodes)
        for what, seeds in self.seed_ranges().items():
            if _overlap(labelled, seeds):
                raise ValueError(
                    f"plan: the DAgger seeds {labelled.start}..{labelled.stop - 1} overlap the {what} seeds "
                    f"{seeds.start}..{seeds.stop - 1}; move dagger.seed"
                )

    def _check_pretrained(self) -> None:
        """A variant trained already names its folder and digest, and nothing a training would use."""
        for name, variant in self.variants.items():
            if not (variant.checkpoint or variant.sha256):
                continue
            if not variant.checkpoint or not _is_sha256(variant.sha256):
                raise ValueError(f"plan: [variants.{name}] must give both checkpoint (a folder) and sha256 (its "
                                 f"model.safetensors' SHA-256: 64 hex digits), got {variant.checkpoint!r} and "
                                 f"{variant.sha256!r}")  # fmt: skip
            if variant.force_adapter or variant.policy or variant.dagger_of:
                raise ValueError(f"plan: [variants.{name}] is a trained checkpoint, which holds its settings; it "
                                 "must not set force_adapter, policy or dagger_of")  # fmt: skip
            rounds = [other for other, v in self.variants.items() if v.dagger_of == name]
            if rounds:
                raise ValueError(f"plan: [variants.{rounds[0]}] is a DAgger round of {name!r}, a trained checkpoint; "
                                 "a round trains its base again, so its base must be trained by the plan")  # fmt: skip

    def pretrained(self, name: str) -> Path | None:
        """The checkpoint folder of a compared policy (or run) trained already; None for one the plan trains."""
        policy = self.policy_of(name)
        variant = self.variants.get(policy)
        return Path(variant.checkpoint) if variant is not None and variant.checkpoint else None

    def resources_of(self, kind: str, device: str) -> Resources:
        """What a stage of ``kind`` asks a cluster for: the plan's ``[resources.<kind>]``, else one CPU (and one
        GPU for a stage that runs a policy, where ``device`` is a GPU)."""
        if kind in self.resources:
            return self.resources[kind]
        return Resources(gpus=1.0 if device.startswith("cuda") and kind in GPU_KINDS else 0.0)

    @property
    def vocabulary_tasks(self) -> tuple[str, ...]:
        """Every task whose instruction the tokenizer learns: the plan's own, then ``vocabulary``'s others."""
        return self.tasks + tuple(task for task in self.vocabulary if task not in self.tasks)

    def runs_of(self, policy: str) -> tuple[str, ...]:
        """A compared policy's runs, one per training seed: the policy's name, then ``<policy>_seed<seed>``
        (one run, its own, for a checkpoint trained already)."""
        if policy in self.variants and self.variants[policy].checkpoint:
            return (policy,)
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

    def conditions(self, task: str, name: str) -> list[Condition]:
        """The evaluation conditions of one trained policy (a compared policy or run), nominal first."""
        return conditions_of(self, task, name)

    def cells(self) -> list[tuple[str, str, Condition]]:
        """Every (task, run, condition) the plan evaluates."""
        return [(t, r, c) for t in self.tasks for r in self.runs for c in self.conditions(t, r)]
