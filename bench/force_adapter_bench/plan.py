"""The plan: what one benchmark run records, trains and evaluates, read from a TOML file.

A plan names the tasks, the policies to compare (``fusions``: each a ``--policy.force_adapter.fusion``
or a named ``[variants.<name>]`` table: a fusion with more ``--policy.force_adapter.*`` options, such
as a force history), the image size, how many expert episodes to record, the training (steps, batch,
the policy's size and optimizer fields as ``--policy.<name>``) and the evaluation (episodes, seeds,
which extra conditions). ``vocabulary`` names more tasks whose instructions the tokenizer learns, so
that plans with different tasks train on the same token ids and their shared cells are the same runs.
``[published]`` holds a paper's own success rates for some of the compared policies, which the report
shows beside the plan's (they change nothing the plan computes).
Every key is checked: an unknown key, task, variant or fusion is an error naming it.
"""

from __future__ import annotations

import importlib
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from lerobot_env_forcesim.sensor import SensorModel
from lerobot_env_forcesim.tasks import TASKS

from force_adapter import ConfigError, ForceAdapterConfig
from force_adapter.fusions import FUSIONS

NOMINAL, FORCE_ZERO, FORCE_REPLAY, NOISY_SENSOR = "nominal", "force_zero", "force_replay", "noisy_sensor"
VARIANT_PREFIX = "variant_"


@dataclass(frozen=True)
class RecordPlan:
    episodes: int = 50
    seed: int = 0  # attempt k uses seed + k, at most 3 x episodes attempts (forcesim-record's cap)


@dataclass(frozen=True)
class TrainPlan:
    steps: int = 4000
    batch_size: int = 16
    save_freq: int = 500
    log_freq: int = 100
    seed: int = 1000
    policy: dict[str, Any] = field(default_factory=dict)  # --policy.<name>=<value>


@dataclass(frozen=True)
class EvalPlan:
    episodes: int = 50
    batch_size: int = 10
    seed: int = 100_000  # episode i uses seed + i
    sensitivity: bool = True  # force zeroed / replaced by another episode's, for policies that read it
    generalization: bool = False  # every non-default variant of each task
    noisy_sensor: dict[str, float] = field(default_factory=dict)  # --env.sensor.<name>=<value>; empty: skipped


@dataclass(frozen=True)
class Variant:
    """A compared policy beyond a bare fusion: the fusion and more ``ForceAdapterConfig`` options."""

    fusion: str
    force_adapter: dict[str, Any] = field(default_factory=dict)  # --policy.force_adapter.<name>=<value>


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
    record: RecordPlan = field(default_factory=RecordPlan)
    train: TrainPlan = field(default_factory=TrainPlan)
    eval: EvalPlan = field(default_factory=EvalPlan)
    published: Published | None = field(default=None, compare=False, repr=False)  # changes nothing the plan computes
    # (policy, baseline) pairs the plan is run to test, on each task's nominal cells: the report's primary
    # comparisons, corrected for their number; every other comparison it shows is exploratory
    primary: tuple[tuple[str, str], ...] = field(default=(), compare=False, repr=False)
    source: str = field(default="", compare=False, repr=False)  # the TOML text

    @property
    def vocabulary_tasks(self) -> tuple[str, ...]:
        """Every task whose instruction the tokenizer learns: the plan's own, then ``vocabulary``'s others."""
        return self.tasks + tuple(task for task in self.vocabulary if task not in self.tasks)

    def fusion_of(self, name: str) -> str:
        """The ``--policy.force_adapter.fusion`` of a compared policy (a fusion, or a variant's)."""
        return self.variants[name].fusion if name in self.variants else name

    def reads_force(self, name: str) -> bool:
        """Whether a compared policy reads the force (its fusion's declaration)."""
        return FUSIONS[self.fusion_of(name)].reads_force

    def has_fvlmoe(self, name: str) -> bool:
        """Whether a compared policy runs FVLMoE, the paper's method."""
        return FUSIONS[self.fusion_of(name)].has_fvlmoe

    def adapter_options(self, name: str) -> dict[str, Any]:
        """Every ``--policy.force_adapter.<name>`` of a compared policy, its fusion included."""
        extra = self.variants[name].force_adapter if name in self.variants else {}
        return {"fusion": self.fusion_of(name), **extra}

    def force_windows(self, name: str) -> tuple[int, int]:
        """(history, future) readings the policy trains on (``force-adapter-force-windows``); (1, 0): none."""
        options = self.adapter_options(name)
        future = self.train.policy.get("chunk_size", 50) if options.get("future_force_coef", 0) > 0 else 0
        return options.get("force_history", 1), future

    def conditions(self, task: str, fusion: str) -> list[str]:
        """The evaluation conditions of one trained policy."""
        conditions = [NOMINAL]
        if self.eval.sensitivity and self.reads_force(fusion):
            conditions += [FORCE_ZERO, FORCE_REPLAY]
        if self.eval.generalization:
            conditions += [VARIANT_PREFIX + v for v in TASKS[task].variants() if v != "default"]
        if self.eval.noisy_sensor:
            conditions.append(NOISY_SENSOR)
        return conditions

    def cells(self) -> list[tuple[str, str, str]]:
        """Every (task, fusion, condition) the plan evaluates."""
        return [(t, f, c) for t in self.tasks for f in self.fusions for c in self.conditions(t, f)]


def load_plan(name_or_path: str | Path) -> Plan:
    """A shipped plan by name (``demo``, ``paper``) or a TOML file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise FileNotFoundError(f"plan file {path} does not exist")
        text = path.read_text()
    else:
        shipped = resources.files(__package__) / "plans" / f"{name_or_path}.toml"
        if not shipped.is_file():
            raise ValueError(
                f"unknown plan {str(name_or_path)!r}; shipped plans: {shipped_plans()}, or give a .toml file"
            )
        text = shipped.read_text()
    return parse_plan(text)


def shipped_plans() -> list[str]:
    return sorted(p.name.removesuffix(".toml") for p in (resources.files(__package__) / "plans").iterdir())


def parse_plan(text: str) -> Plan:
    """Parse and check a plan's TOML text."""
    data = tomllib.loads(text)
    sections = {"record": RecordPlan, "train": TrainPlan, "eval": EvalPlan}
    top = {f.name for f in fields(Plan)} - {"source"}
    _check_keys("plan", data, top)
    for key in ("name", "tasks", "fusions"):
        if key not in data:
            raise ValueError(f"plan: missing key {key!r}")
    parts = {name: _section(name, cls, data.get(name, {})) for name, cls in sections.items()}
    variants = _typed("variants", data.get("variants", {}), dict)
    plan = Plan(
        name=_typed("name", data["name"], str),
        tasks=tuple(_typed("tasks", data["tasks"], list)),
        fusions=tuple(_typed("fusions", data["fusions"], list)),
        variants={name: _variant(name, table) for name, table in variants.items()},
        vocabulary=tuple(_typed("vocabulary", data.get("vocabulary", []), list)),
        policy_type=_typed("policy_type", data.get("policy_type", "pi0_force"), str),
        image_size=_typed("image_size", data.get("image_size", 64), int),
        published=_published(data["published"]) if "published" in data else None,
        primary=tuple(_pair(pair) for pair in _typed("primary", data.get("primary", []), list)),
        source=text,
        **parts,
    )
    _validate(plan)
    _check_policy_configs(plan)
    return plan


def _section(name: str, cls: type, data: Any) -> Any:
    if not isinstance(data, dict):
        raise ValueError(f"plan: [{name}] must be a table, got {data!r}")
    _check_keys(f"[{name}]", data, {f.name for f in fields(cls)})
    for f in fields(cls):
        if f.name in data:
            default = getattr(cls(), f.name)
            _typed(f"{name}.{f.name}", data[f.name], type(default))
    return cls(**data)


def _variant(name: str, data: Any) -> Variant:
    """A ``[variants.<name>]`` table, its options checked by building the adapter's config."""
    if not isinstance(data, dict):
        raise ValueError(f"plan: [variants.{name}] must be a table, got {data!r}")
    _check_keys(f"[variants.{name}]", data, {f.name for f in fields(Variant)})
    if "fusion" not in data:
        raise ValueError(f"plan: [variants.{name}] must name its fusion")
    if name in FUSIONS:
        raise ValueError(f"plan: variant {name!r} has a fusion's name; name it after what it adds")
    options = _typed(f"variants.{name}.force_adapter", data.get("force_adapter", {}), dict)
    known = {f.name for f in fields(ForceAdapterConfig)} - {"fusion"}
    _check_keys(f"[variants.{name}.force_adapter]", options, known)
    try:
        ForceAdapterConfig(fusion=data["fusion"], **options)
    except ConfigError as error:
        raise ValueError(f"plan: [variants.{name}]: {error}") from None
    return Variant(fusion=data["fusion"], force_adapter=options)


def _pair(data: Any) -> tuple[str, str]:
    if not (isinstance(data, list) and len(data) == 2 and all(isinstance(name, str) for name in data)):
        raise ValueError(f"plan: primary comparisons are [policy, baseline] pairs of names, got {data!r}")
    return data[0], data[1]


def _published(data: Any) -> Published:
    """The ``[published]`` table: ``source`` and ``[published.success]``, task -> {policy: rate}."""
    if not isinstance(data, dict):
        raise ValueError(f"plan: [published] must be a table, got {data!r}")
    _check_keys("[published]", data, {"source", "success"})
    for key in ("source", "success"):
        if key not in data:
            raise ValueError(f"plan: [published] must have {key!r}")
    success = _typed("published.success", data["success"], dict)
    for task, rates in success.items():
        for policy, value in _typed(f"published.success.{task}", rates, dict).items():
            if not 0 <= _typed(f"published.success.{task}.{policy}", value, float) <= 1:
                raise ValueError(f"plan: published.success.{task}.{policy} must be a rate in [0, 1], got {value!r}")
    return Published(source=_typed("published.source", data["source"], str), success=success)


def _check_policy_configs(plan: Plan) -> None:
    """Build each compared policy's config from the plan, through the config class and decoder that
    ``lerobot-train`` uses, so that an unknown policy type or field, or a value the policy refuses, is an
    error before any stage runs, not after hours of recording and training."""
    import draccus
    from lerobot.configs.policies import PreTrainedConfig

    try:  # registers the type, as LeRobot's plugin discovery does
        importlib.import_module(f"lerobot_policy_{plan.policy_type}")
        config_class = PreTrainedConfig.get_choice_class(plan.policy_type)
    except (ImportError, KeyError):
        raise ValueError(
            f"plan: unknown policy_type {plan.policy_type!r}: no installed package lerobot_policy_{plan.policy_type} "
            "registers it (the force-aware types: pi0_force, pi05_force, smolvla_force)"
        ) from None
    for name in plan.fusions:
        fields_ = {**plan.train.policy, "force_adapter": plan.adapter_options(name), "device": "cpu"}
        try:
            draccus.decode(config_class, fields_)
        except (draccus.utils.DecodingError, ConfigError, ValueError) as error:
            raise ValueError(
                f"plan: [train.policy] for {name!r} does not make a {plan.policy_type} config: {error}"
            ) from None


def _check_keys(where: str, data: dict, known: set[str]) -> None:
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"plan {where}: unknown keys {unknown}; known: {sorted(known)}")


def _typed(name: str, value: Any, kind: type) -> Any:
    ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        ok = True
    if not ok:
        raise ValueError(f"plan: {name} must be a {kind.__name__}, got {value!r}")
    return value


def _validate(plan: Plan) -> None:
    for what, name in (("name", plan.name), *(("variant", variant) for variant in plan.variants)):
        if not name.isidentifier():
            raise ValueError(f"plan: {what} {name!r} must be an identifier (letters, digits, _): it names folders")
    if not plan.tasks:
        raise ValueError("plan: tasks must name at least one task")
    for key, tasks in (("tasks", plan.tasks), ("vocabulary", plan.vocabulary)):
        for task in tasks:
            if task not in TASKS:
                raise ValueError(f"plan: {key} names unknown task {task!r}; tasks: {sorted(TASKS)}")
    if not plan.fusions:
        raise ValueError("plan: fusions must name at least one fusion")
    for fusion in plan.fusions:
        if fusion not in FUSIONS and fusion not in plan.variants:
            raise ValueError(
                f"plan: unknown fusion {fusion!r}; fusions: {list(FUSIONS)}, variants: {sorted(plan.variants)}"
            )
    for task, rates in (plan.published.success if plan.published else {}).items():
        if task not in plan.tasks:
            raise ValueError(f"plan: published.success names task {task!r}, not one of tasks {list(plan.tasks)}")
        unknown = sorted(set(rates) - set(plan.fusions))
        if unknown:
            raise ValueError(f"plan: published.success.{task} names {unknown}, not in fusions {list(plan.fusions)}")
    for policy, baseline in plan.primary:
        if policy == baseline or {policy, baseline} - set(plan.fusions):
            raise ValueError(
                f"plan: primary comparison [{policy!r}, {baseline!r}] must name two of fusions {list(plan.fusions)}"
            )
    if len(set(plan.tasks)) < len(plan.tasks) or len(set(plan.fusions)) < len(plan.fusions):
        raise ValueError(f"plan: tasks {list(plan.tasks)} and fusions {list(plan.fusions)} must not repeat")
    positive = {
        "image_size": plan.image_size, "record.episodes": plan.record.episodes, "train.steps": plan.train.steps,
        "train.batch_size": plan.train.batch_size, "train.save_freq": plan.train.save_freq,
        "train.log_freq": plan.train.log_freq, "eval.episodes": plan.eval.episodes,
        "eval.batch_size": plan.eval.batch_size,
    }  # fmt: skip
    for name, value in positive.items():
        if value <= 0:
            raise ValueError(f"plan: {name} must be > 0, got {value}")
    if plan.image_size < 32:
        raise ValueError(f"plan: image_size must be >= 32 (the video encoder's minimum), got {plan.image_size}")
    for key in ("type", "device", "tokenizer", "force_adapter.fusion", "push_to_hub"):
        if key in plan.train.policy:
            raise ValueError(f"plan: [train.policy] must not set {key!r}; the benchmark sets it")
    for name in ("record.seed", "train.seed", "eval.seed"):
        section, key = name.split(".")
        if getattr(getattr(plan, section), key) < 0:
            raise ValueError(f"plan: {name} must be >= 0, got {getattr(getattr(plan, section), key)}")
    sensor_fields = {f.name for f in fields(SensorModel)}
    for name, value in plan.eval.noisy_sensor.items():
        if name not in sensor_fields:
            raise ValueError(
                f"plan: eval.noisy_sensor has unknown key {name!r}; SensorModel fields: {sorted(sensor_fields)}"
            )
        _typed(f"eval.noisy_sensor.{name}", value, float)
    try:  # the sensor lerobot-eval's --env.sensor.* options build, checked now rather than after the trainings
        SensorModel(**plan.eval.noisy_sensor)
    except ValueError as error:
        raise ValueError(f"plan: eval.noisy_sensor: {error}") from None
    recorded = range(plan.record.seed, plan.record.seed + 3 * plan.record.episodes)
    evaluated = range(plan.eval.seed, plan.eval.seed + plan.eval.episodes)
    if recorded.start < evaluated.stop and evaluated.start < recorded.stop:
        raise ValueError(
            f"plan: evaluation seeds {evaluated.start}..{evaluated.stop - 1} overlap the seeds recording may use "
            f"({recorded.start}..{recorded.stop - 1}, up to 3 x record.episodes attempts); move eval.seed"
        )
