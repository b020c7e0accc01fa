"""A plan's TOML file read into a `Plan` (`force_adapter_bench.plan`), every key typed.

``load_plan`` takes a shipped plan's name (``demo``, ``paper``, ...) or a file; ``parse_plan`` the text.
An unknown key or a value of the wrong type is an error naming it; the plan's dataclasses check their
values as they are made (overlapping seed ranges, a learning-curve step that is no checkpoint, a DAgger
round of a policy that is not trained), and the policy fields are checked here against the policy type's
own config (built as ``lerobot-train`` builds it): a mistake stops the run before hours of work.
"""

from __future__ import annotations

import importlib
import math
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from force_adapter import ConfigError, ForceAdapterConfig
from force_adapter.fusions import FUSIONS

from .plan import (
    DaggerPlan,
    EvalPlan,
    Plan,
    Published,
    RecordPlan,
    Resources,
    TrainPlan,
    Variant,
)
from .stages import StageId

LEARNING_RATES = ("optimizer_lr", "scheduler_decay_lr")  # a policy config's rates: NaN trains to NaN, < 0 ascends


def load_plan(name_or_path: str | Path) -> Plan:
    """A shipped plan by name (``demo``, ``paper``) or a TOML file (a path ending in ``.toml``, or a file)."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.is_file():  # a folder named like a shipped plan is no plan file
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
    sections = {"record": RecordPlan, "train": TrainPlan, "eval": EvalPlan, "dagger": DaggerPlan}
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
        variants=_with_dagger_bases({name: _variant(name, table) for name, table in variants.items()}),
        vocabulary=tuple(_typed("vocabulary", data.get("vocabulary", []), list)),
        policy_type=_typed("policy_type", data.get("policy_type", "pi0_force"), str),
        image_size=_typed("image_size", data.get("image_size", 64), int),
        wrist_camera=_typed("wrist_camera", data.get("wrist_camera", "legacy"), str),
        published=_published(data["published"]) if "published" in data else None,
        primary=tuple(_pair(pair) for pair in _typed("primary", data.get("primary", []), list)),
        resources=_resources(data.get("resources", {})),
        source=text,
        **parts,
    )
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
    if name in FUSIONS:
        raise ValueError(f"plan: variant {name!r} has a fusion's name; name it after what it adds")
    if "dagger_of" in data:
        base = _typed(f"variants.{name}.dagger_of", data["dagger_of"], str)
        if set(data) != {"dagger_of"}:
            raise ValueError(
                f"plan: [variants.{name}] is a DAgger round of {base!r} and takes all its settings; it must not set "
                f"{sorted(set(data) - {'dagger_of'})}"
            )
        return Variant(fusion="", dagger_of=base)  # its settings are its base's (`_with_dagger_bases`)
    if "fusion" not in data:
        raise ValueError(f"plan: [variants.{name}] must name its fusion")
    options = _typed(f"variants.{name}.force_adapter", data.get("force_adapter", {}), dict)
    known = {f.name for f in fields(ForceAdapterConfig)} - {"fusion"}
    _check_keys(f"[variants.{name}.force_adapter]", options, known)
    try:
        ForceAdapterConfig(fusion=data["fusion"], **options)
    except ConfigError as error:
        raise ValueError(f"plan: [variants.{name}]: {error}") from None
    policy = _typed(f"variants.{name}.policy", data.get("policy", {}), dict)
    trained = {key: _typed(f"variants.{name}.{key}", data[key], str) for key in ("checkpoint", "sha256") if key in data}
    return Variant(fusion=data["fusion"], force_adapter=options, policy=policy, **trained)


def _with_dagger_bases(variants: dict[str, Variant]) -> dict[str, Variant]:
    """Each DAgger variant with its base policy's fusion, adapter options and policy fields."""
    resolved = {}
    for name, variant in variants.items():
        base = variant.dagger_of
        if base:
            if base in variants and variants[base].dagger_of:
                raise ValueError(
                    f"plan: [variants.{name}] is a DAgger round of {base!r}, itself a DAgger round; one round is supported"
                )
            if base not in FUSIONS and base not in variants:
                raise ValueError(
                    f"plan: [variants.{name}].dagger_of names {base!r}, no fusion ({list(FUSIONS)}) or variant "
                    f"({sorted(variants)})"
                )
            settings = variants.get(base, Variant(fusion=base))
            variant = Variant(settings.fusion, settings.force_adapter, settings.policy, dagger_of=base)
        resolved[name] = variant
    return resolved


def _pair(data: Any) -> tuple[str, str]:
    if not (isinstance(data, list) and len(data) == 2 and all(isinstance(name, str) for name in data)):
        raise ValueError(f"plan: primary comparisons are [policy, baseline] pairs of names, got {data!r}")
    return data[0], data[1]


def _resources(data: Any) -> dict[str, Resources]:
    """The ``[resources.<kind>]`` tables: what a stage of each kind asks a cluster for."""
    kinds = StageId.PARTS
    _check_keys("[resources]", _typed("resources", data, dict), set(kinds))
    found = {}
    for kind, table in data.items():
        _check_keys(f"[resources.{kind}]", _typed(f"resources.{kind}", table, dict),
                    {f.name for f in fields(Resources)})  # fmt: skip
        try:
            found[kind] = Resources(**table)
        except ValueError as error:
            message, key = error.args
            raise ValueError(f"plan: resources.{kind}.{key} {message}") from None
    return found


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
        fields_ = {**plan.policy_fields(name), "force_adapter": plan.adapter_options(name), "device": "cpu"}
        try:
            config = draccus.decode(config_class, fields_)
        except (draccus.utils.DecodingError, ConfigError, ValueError) as error:
            raise ValueError(
                f"plan: [train.policy] for {name!r} does not make a {plan.policy_type} config: {error}"
            ) from None
        rates = {key: getattr(config, key) for key in LEARNING_RATES if hasattr(config, key)}
        bad = {key: rate for key, rate in rates.items()  # the optimizer's rate > 0, the decay's >= 0
               if not math.isfinite(rate) or rate < 0 or (key == "optimizer_lr" and rate == 0)}  # fmt: skip
        if bad:
            raise ValueError(f"plan: [train.policy] for {name!r} sets learning rates that are not finite and > 0 "
                             f"(decay: >= 0): {bad}")  # fmt: skip
        if config.n_action_steps in plan.eval.action_steps:
            raise ValueError(
                f"plan: eval.action_steps holds {config.n_action_steps}, {name!r}'s own n_action_steps (its cells "
                "are the nominal ones): list only other counts"
            )
        longer = [k for k in plan.eval.action_steps if k > config.chunk_size]
        if longer:
            raise ValueError(
                f"plan: eval.action_steps {longer} exceed {name!r}'s chunk_size = {config.chunk_size}: a chunk "
                "holds no more actions"
            )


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
