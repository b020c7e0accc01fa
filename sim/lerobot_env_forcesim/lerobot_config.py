"""``--env.type=forcesim``: the simulator as a LeRobot env, for ``lerobot-eval`` and ``lerobot-train``.

    lerobot-eval --env.type=forcesim --env.task=insert_plug --policy.path=<checkpoint>

Observation keys map onto the dataset's names: ``pixels/front`` -> ``observation.images.front``,
``pixels/wrist`` -> ``observation.images.wrist``, ``agent_pos`` -> ``observation.state``,
``force`` -> ``observation.force``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from .gym_ids import gym_id
from .sensor import SensorModel
from .tasks import TASKS


@EnvConfig.register_subclass("forcesim")
@dataclass
class ForceSimEnvConfig(EnvConfig):
    task: str | None = "insert_plug"
    variant: str = "default"
    fps: int = 20
    image_size: int = 128
    sensor: SensorModel = field(default_factory=SensorModel)  # --env.sensor.force_noise=0.2 ...
    # One JSON line per finished episode (keyed by its seed): the metrics lerobot-eval does not keep.
    metrics_path: str | None = None
    # "zero", or a .npy of [episodes, steps, 6] force traces: what the policy sees instead of the force.
    force_override: str | None = None
    wrist_camera: str = "legacy"  # "tool": along the tool at its tip (`scene.WRIST_CAMERAS`)
    # A folder: each seeded episode's steps with the task expert's action for them (`expert_labels.py`).
    expert_labels: str | None = None
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            "action": "action",
            "agent_pos": "observation.state",
            "pixels/front": "observation.images.front",
            "pixels/wrist": "observation.images.wrist",
            "force": "observation.force",
        }
    )

    def __post_init__(self) -> None:
        image = PolicyFeature(FeatureType.VISUAL, (self.image_size, self.image_size, 3))
        self.features = {
            "action": PolicyFeature(FeatureType.ACTION, (6,)),
            "agent_pos": PolicyFeature(FeatureType.STATE, (7,)),
            "pixels/front": image,
            "pixels/wrist": image,
            "force": PolicyFeature(FeatureType.ENV, (6,)),
        }

    @property
    def package_name(self) -> str:
        return "lerobot_env_forcesim"

    @property
    def gym_id(self) -> str:
        """The task's gymnasium id; an unknown task or variant raises listing the known ones (LeRobot asks for
        it when it makes the env; draccus would hide a message raised while parsing)."""
        if self.task not in TASKS:
            raise ValueError(f"--env.task must be one of {sorted(TASKS)}, got {self.task!r}")
        if self.variant not in TASKS[self.task].variants():
            raise ValueError(
                f"--env.variant must be one of {list(TASKS[self.task].variants())} for {self.task}, got {self.variant!r}"
            )
        return gym_id(self.task)

    def sim_settings(self) -> dict[str, Any]:
        """LeRobot's settings for a gymnasium env, with the task's instruction as the prompt ``lerobot-eval``
        gives the policy (the one its episodes were recorded with; LeRobot's default is the task's name)."""
        settings = super().sim_settings()
        settings["kwargs"]["instruction"] = TASKS[self.task].instruction
        return settings

    @property
    def gym_kwargs(self) -> dict:
        return {
            "variant": self.variant,
            "image_size": self.image_size,
            "control_hz": self.fps,
            "sensor": self.sensor,
            "render_mode": "rgb_array",
            "metrics_path": self.metrics_path,
            "force_override": self.force_override,
            "wrist_camera": self.wrist_camera,
            "expert_labels": self.expert_labels,
        }
