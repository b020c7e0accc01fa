"""Gymnasium ids: ``forcesim/<Task>-v<N>``, one per task, variant as a kwarg: a task's name ends in
``_v<N>`` from its second version on (``press_pump_v1`` -> ``forcesim/PressPump-v1``), else version 0
(``insert_plug`` -> ``forcesim/InsertPlug-v0``)."""

from __future__ import annotations

import re

import gymnasium as gym

from .tasks import TASKS

NAMESPACE = "forcesim"


def gym_id(task: str) -> str:
    base, version = (match[1], match[2]) if (match := re.fullmatch(r"(.+)_v(\d+)", task)) else (task, "0")
    return f"{NAMESPACE}/{''.join(part.title() for part in base.split('_'))}-v{version}"


def register_envs() -> None:
    for name, cls in TASKS.items():
        if gym_id(name) not in gym.registry:
            gym.register(
                id=gym_id(name),
                entry_point="lerobot_env_forcesim.env:ForceSimEnv",
                kwargs={"task": name},
                max_episode_steps=cls.max_steps,
            )
