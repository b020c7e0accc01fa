"""Gymnasium ids: ``forcesim/<Task>-v0`` (e.g. ``forcesim/InsertPlug-v0``), one per task, variant as a kwarg."""

from __future__ import annotations

import gymnasium as gym

from .tasks import TASKS

NAMESPACE = "forcesim"


def gym_id(task: str) -> str:
    return f"{NAMESPACE}/{''.join(part.title() for part in task.split('_'))}-v0"


def register_envs() -> None:
    for name, cls in TASKS.items():
        if gym_id(name) not in gym.registry:
            gym.register(
                id=gym_id(name),
                entry_point="lerobot_env_forcesim.env:ForceSimEnv",
                kwargs={"task": name},
                max_episode_steps=cls.max_steps,
            )
