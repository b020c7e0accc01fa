"""A noisy closed-loop expert as the "policy" of a labelled episode (tests of the DAgger labels)."""

from __future__ import annotations

import numpy as np
from lerobot_env_forcesim.env import ACTION_LIMIT, ForceSimEnv
from lerobot_env_forcesim.expert_labels import ShadowExpert


def drive(env: ForceSimEnv, seed: int, steps: int | None = None) -> np.ndarray:
    """An episode on ``seed``: the shadowing expert's action plus 0.5 mm of noise a step; the actions [T, 6]."""
    rng, expert, taken = np.random.default_rng(seed), ShadowExpert(env.task.name), []
    observation, _ = env.reset(seed=seed)
    expert.reset(env, observation)
    for _ in range(steps or env.task.max_steps):
        action = expert.label(env, observation) + rng.normal(0, 0.0005, 6).astype(np.float32) * [1, 1, 1, 0, 0, 0]
        taken.append(np.clip(action, -ACTION_LIMIT, ACTION_LIMIT).astype(np.float32))
        observation, _, terminated, _, _ = env.step(action)
        if terminated:
            break
    return np.stack(taken)
