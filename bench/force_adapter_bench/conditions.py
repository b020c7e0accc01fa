"""What a trained policy is evaluated under: a `Condition`, one of the kinds of `CONDITION_KINDS`.

A condition is its name, the string that names its cell and folders: a kind's name (``nominal``,
``force_zero``) or, for a kind with an argument, ``<kind>_<arg>`` (``step_2000``, ``fault_drift_2``,
``variant_occluded``, ``actions_5``). Each kind says which of a plan's runs meet it, the options it adds
to ``lerobot-eval`` (``--env.*``, ``--policy.*``), which checkpoint it evaluates and which report table
holds its cells. A new kind is one row of the table and the function that lists its arguments.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Self

from lerobot_env_forcesim.tasks import TASKS

if TYPE_CHECKING:
    from .layout import Layout
    from .plan import Plan

Options = dict[str, object]


@dataclass(frozen=True)
class ConditionKind:
    """One kind of condition. ``args(plan, task, run)`` lists the arguments of the kind's conditions that
    ``run`` meets on ``task`` (``[""]``: the one condition of a kind without arguments; ``[]``: none)."""

    args: Callable[[Plan, str, str], list[str]]
    table: str  # the report table its cells belong to
    env: Callable[[Plan, Layout, str, str], Options] = lambda plan, layout, task, arg: {}  # --env.<name>: (plan,
    # layout, task, arg) -> options
    policy: Callable[[str], Options] = lambda arg: {}  # --policy.<name> at evaluation
    step: Callable[[str], int | None] = lambda arg: None  # the evaluated checkpoint's step; None: the last
    label: Callable[[str, str], str] = lambda name, arg: name  # (name, arg) -> its report column's label
    compared: bool = True  # its cells enter the paired comparisons and the success plots
    needs_recording: bool = False  # it replays the recorded force traces
    takes_arg: bool = False


def _always(plan: Plan, task: str, run: str) -> list[str]:
    return [""]


def _zeroed(plan: Plan, task: str, run: str) -> list[str]:
    return [""] if plan.eval.sensitivity and plan.reads_force(run) else []


def _replayed(plan: Plan, task: str, run: str) -> list[str]:
    return _zeroed(plan, task, run) if plan.eval.replayed_force else []


def _variants(plan: Plan, task: str, run: str) -> list[str]:
    return [v for v in TASKS[task].variants() if v != "default"] if plan.eval.generalization else []


def _noisy_sensor(plan: Plan, task: str, run: str) -> list[str]:
    return [""] if plan.eval.noisy_sensor else []


def _faults(plan: Plan, task: str, run: str) -> list[str]:
    # a policy that gets no force information meets the faults unchanged
    return list(plan.eval.fault_severities()) if plan.reads_force(run) else []


def _sensor(options: dict[str, float]) -> Options:
    return {f"sensor.{name}": value for name, value in options.items()}


def _zeroed_force(plan: Plan, layout: Layout, task: str, arg: str) -> Options:
    return {"force_override": "zero"}


def _replayed_force(plan: Plan, layout: Layout, task: str, arg: str) -> Options:
    """Another recorded episode's force readings in place of the scene's."""
    return {"force_override": layout.force_traces(task)}


def _scene_variant(plan: Plan, layout: Layout, task: str, arg: str) -> Options:
    return {"variant": arg}


def _noisier_sensor(plan: Plan, layout: Layout, task: str, arg: str) -> Options:
    return _sensor(plan.eval.noisy_sensor)


def _sensor_fault(plan: Plan, layout: Layout, task: str, arg: str) -> Options:
    return _sensor(plan.eval.fault_severities()[arg])


def _control_rates(plan: Plan, task: str, run: str) -> list[str]:
    return [str(hz) for hz in plan.eval.control_rates]


def _control_rate(plan: Plan, layout: Layout, task: str, arg: str) -> Options:
    """The env's control rate: setpoints a second (the recordings' is the env's default, 20)."""
    return {"fps": int(arg)}


def _action_steps(plan: Plan, task: str, run: str) -> list[str]:
    return [str(k) for k in plan.eval.action_steps]


def _curve(plan: Plan, task: str, run: str) -> list[str]:
    # a checkpoint trained elsewhere comes without its earlier ones
    return [str(step) for step in plan.eval.curve] if plan.pretrained(run) is None else []


CONDITION_KINDS: dict[str, ConditionKind] = {  # in the order a run's conditions are evaluated
    "nominal": ConditionKind(_always, "nominal"),
    "force_zero": ConditionKind(_zeroed, "sensitivity", env=_zeroed_force),
    "force_replay": ConditionKind(_replayed, "sensitivity", env=_replayed_force, needs_recording=True),
    "variant": ConditionKind(_variants, "generalization", env=_scene_variant, takes_arg=True,
                             label=lambda name, arg: arg),
    "noisy_sensor": ConditionKind(_noisy_sensor, "generalization", env=_noisier_sensor),
    "control_rate": ConditionKind(_control_rates, "generalization", env=_control_rate, takes_arg=True,
                                  label=lambda name, arg: f"{arg} Hz"),
    "fault": ConditionKind(_faults, "robustness", env=_sensor_fault, compared=False, takes_arg=True),
    "actions": ConditionKind(_action_steps, "action_steps", policy=lambda arg: {"n_action_steps": int(arg)},
                             takes_arg=True),
    "step": ConditionKind(_curve, "curve", step=int, compared=False, takes_arg=True),
}  # fmt: skip


class Condition(str):
    """A condition's name, parsed once: ``Condition("step_2000").kind == "step"``, ``.arg == "2000"``. It is
    the string it names, so cells keyed by the names their files hold find it."""

    kind: str
    arg: str

    def __new__(cls, name: str) -> Self:
        kind, arg = _split(name)
        condition = super().__new__(cls, name)
        condition.kind, condition.arg = kind, arg
        return condition

    @classmethod
    def of(cls, kind: str, arg: str = "") -> Self:
        return cls(f"{kind}_{arg}" if arg else kind)

    @property
    def spec(self) -> ConditionKind:
        return CONDITION_KINDS[self.kind]

    def env_options(self, plan: Plan, layout: Layout, task: str) -> Options:
        return self.spec.env(plan, layout, task, self.arg)

    def policy_options(self) -> Options:
        return self.spec.policy(self.arg)

    @property
    def label(self) -> str:
        """Its column's label in the report."""
        return self.spec.label(str(self), self.arg)

    @property
    def step(self) -> int | None:
        """The training step whose checkpoint this condition evaluates; None: the training's last."""
        return self.spec.step(self.arg)


def _split(name: str) -> tuple[str, str]:
    kind = CONDITION_KINDS.get(name)
    if kind is not None and not kind.takes_arg:
        return name, ""
    for prefix, kind in CONDITION_KINDS.items():
        if kind.takes_arg and name.startswith(f"{prefix}_") and len(name) > len(prefix) + 1:
            return prefix, name[len(prefix) + 1 :]
    known = [k if not v.takes_arg else f"{k}_<arg>" for k, v in CONDITION_KINDS.items()]
    raise ValueError(f"{name!r} is no evaluation condition; conditions are {', '.join(known)}")


def conditions_of(plan: Plan, task: str, run: str) -> list[Condition]:
    """The conditions ``run`` (a compared policy or run) is evaluated under on ``task``, nominal first."""
    return [Condition.of(kind, arg) for kind, spec in CONDITION_KINDS.items() for arg in spec.args(plan, task, run)]


NOMINAL = Condition("nominal")
FORCE_ZERO, FORCE_REPLAY, NOISY_SENSOR = Condition("force_zero"), Condition("force_replay"), Condition("noisy_sensor")
