"""A minimal LeRobot env with a force reading: what `lerobot-eval` runs in the plugin's tests, in a second.

``--env.type=force_test --env.task=Press-v0 --env.discover_packages_path=force_test_env``:
observations ``pixels/front`` (56 px), ``agent_pos`` (4) and ``force`` (6, reaching the policy as
``observation.force``); success when the mean action's sign has followed the vertical force.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import gymnasium as gym
import numpy as np
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from offline_assets import ACTION_DIM, IMAGE, STATE_DIM, TASK

EPISODE_STEPS = 6


class ForcePressEnv(gym.Env):
    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = "rgb_array") -> None:
        self.render_mode = render_mode
        self.task_description = TASK
        self.observation_space = gym.spaces.Dict({
            "pixels": gym.spaces.Dict({"front": gym.spaces.Box(0, 255, (IMAGE, IMAGE, 3), np.uint8)}),
            "agent_pos": gym.spaces.Box(-np.inf, np.inf, (STATE_DIM,), np.float32),
            "force": gym.spaces.Box(-np.inf, np.inf, (6,), np.float32),
        })  # fmt: skip
        self.action_space = gym.spaces.Box(-3.0, 3.0, (ACTION_DIM,), np.float32)

    def _observation(self) -> dict:
        self._force = self.np_random.normal(size=6).astype(np.float32)
        self._image = self.np_random.integers(0, 255, (IMAGE, IMAGE, 3), dtype=np.uint8)
        state = self.np_random.normal(size=STATE_DIM).astype(np.float32)
        return {"pixels": {"front": self._image}, "agent_pos": state, "force": self._force}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._steps, self._agree = 0, 0
        return self._observation(), {"is_success": False}

    def step(self, action: np.ndarray):
        self._agree += int(np.sign(action.mean()) == np.sign(self._force[2]))
        self._steps += 1
        done = self._steps >= EPISODE_STEPS
        success = done and self._agree == self._steps
        return self._observation(), float(success), done, False, {"is_success": success}

    def render(self) -> np.ndarray:
        return self._image


gym.register(id=f"{__name__}/Press-v0", entry_point=ForcePressEnv, max_episode_steps=EPISODE_STEPS)


@EnvConfig.register_subclass("force_test")
@dataclass
class ForceTestEnvConfig(EnvConfig):
    task: str | None = "Press-v0"
    fps: int = 10
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            "action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,)),
            "agent_pos": PolicyFeature(FeatureType.STATE, (STATE_DIM,)),
            "pixels/front": PolicyFeature(FeatureType.VISUAL, (IMAGE, IMAGE, 3)),
            "force": PolicyFeature(FeatureType.ENV, (6,)),
        }
    )
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            "action": "action",
            "agent_pos": "observation.state",
            "pixels/front": "observation.images.front",
            "force": "observation.force",
        }
    )

    @property
    def package_name(self) -> str:
        return __name__

    @property
    def gym_kwargs(self) -> dict:
        return {"render_mode": "rgb_array"}
