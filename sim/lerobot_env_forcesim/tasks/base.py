"""What a task provides to `ForceSimEnv`: its tool, its objects, randomization, metrics and success."""

from __future__ import annotations

import abc
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np


@dataclass
class StepView:
    """What a task sees after each control step (world frame; force on the tool, N)."""

    tcp_pos: np.ndarray
    wrench: np.ndarray  # [6] the tared exact mean wrench in the sensor frame


CONTACT_FORCE = 1.0  # N: a step whose contact force exceeds this counts as in contact


@dataclass
class EpisodeMetrics:
    peak_force: float = 0.0
    peak_torque: float = 0.0
    contact_force_sum: float = 0.0  # N, summed over the steps in contact
    contact_steps: int = 0
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def mean_contact_force(self) -> float:
        """Mean contact force (N) over the steps in contact; 0 if the tool never touched anything."""
        return self.contact_force_sum / self.contact_steps if self.contact_steps else 0.0


class Task(abc.ABC):
    """One contact-rich task; subclasses define the geometry, the randomization and the success test."""

    name: str
    instruction: str
    max_steps: int = 300
    force_limit: float = 60.0  # N; exceeding it fails the episode

    def __init__(self, variant: str = "default") -> None:
        if variant not in self.variants():
            raise ValueError(f"task {self.name!r} has variants {sorted(self.variants())}, got {variant!r}")
        self.variant = variant

    def __reduce__(self):
        """Pickle as a fresh task of the same variant (its MuJoCo handles cannot be pickled): what
        ``lerobot-eval``'s ``env.call("task")`` on an `AsyncVectorEnv` sends between processes."""
        return type(self), (self.variant,)

    @classmethod
    def variants(cls) -> tuple[str, ...]:
        return ("default",)

    @abc.abstractmethod
    def tool(self) -> ET.Element:
        """``<body name="tool">`` below the F/T sensor, with a site ``tcp`` at the working point."""

    @abc.abstractmethod
    def objects(self) -> list[ET.Element]:
        """Bodies added to the world (placed at reset through mocap bodies or joints)."""

    @abc.abstractmethod
    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Randomize the objects (before the settle steps) and clear the episode's state."""

    @abc.abstractmethod
    def perceived_target(self) -> np.ndarray:
        """Where the cameras put the goal, [3] (world, m): what a vision-only policy could know."""

    @abc.abstractmethod
    def update(self, model: mujoco.MjModel, data: mujoco.MjData, view: StepView) -> None:
        """Advance the task's state after a control step."""

    @abc.abstractmethod
    def succeeded(self) -> bool: ...

    def failed(self) -> bool:
        return self.metrics.peak_force > self.force_limit

    def start_episode(self) -> None:
        self.metrics = EpisodeMetrics()

    def record_wrench(self, view: StepView) -> None:
        force = float(np.linalg.norm(view.wrench[:3]))
        self.metrics.peak_force = max(self.metrics.peak_force, force)
        if force > CONTACT_FORCE:
            self.metrics.contact_force_sum += force
            self.metrics.contact_steps += 1
        self.metrics.peak_torque = max(self.metrics.peak_torque, float(np.linalg.norm(view.wrench[3:])))
