"""Randomized stress episodes: does the physics stay finite and calm whatever the arm is told to do?

Each episode draws a task variant and a driver from its seed: the force-guided expert, the expert
blind to force (which pushes hard), or random actions biased into contact, each with random action
noise. It runs the task's full ``max_steps`` and keeps going after the env reports termination, so
that contacts stay loaded; it records what would reveal a blow-up.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from .env import ACTION_LIMIT, ForceSimEnv
from .experts import make_expert

DRIVERS = ("expert", "blind_expert", "random")
INTO_CONTACT = np.array([0.0, 0.0, -0.004, 0.0, 0.0, 0.0])  # m per step, the random driver's downward bias
SPEED_LIMIT = 5.0  # rad/s; the Panda's joints top out at 2.6


@dataclass
class StressResult:
    task: str
    variant: str
    driver: str
    seed: int
    steps: int
    unstable: bool  # the env's flag (non-finite state, MuJoCo's bad-state reset), a non-finite observation or a joint faster than SPEED_LIMIT
    max_joint_speed: float  # rad/s, arm joints
    max_reading_n: float  # largest |F| the sensor reported
    solver_warnings: int  # all of MuJoCo's warning counters (contact buffer full, bad states, ...)

    def as_dict(self) -> dict:
        return asdict(self)


def stress_episode(envs: dict[str, ForceSimEnv], seed: int, driver: str | None = None) -> StressResult:
    """One randomized episode on one of ``envs`` (variant -> env of the same task), chosen by ``seed``.

    ``driver`` (one of DRIVERS) overrides the one the seed draws.
    """
    if driver is not None and driver not in DRIVERS:
        raise ValueError(f"driver must be one of {DRIVERS}, got {driver!r}")
    rng = np.random.default_rng(seed)
    variant = sorted(envs)[rng.integers(len(envs))]
    env = envs[variant]
    drawn = DRIVERS[rng.integers(len(DRIVERS))]  # drawn even when overridden: the seed's later draws stay put
    driver = driver or drawn
    noise = rng.uniform(0.0, 0.5)  # fraction of ACTION_LIMIT
    observation, _ = env.reset(seed=seed)
    expert = make_expert(env.task.name, use_force=driver == "expert")
    expert.reset(env, observation)
    max_speed = max_reading = 0.0
    unstable = False
    for step in range(1, env.task.max_steps + 1):
        base = INTO_CONTACT if driver == "random" else expert.act(observation)
        action = base + rng.uniform(-1, 1, 6) * ACTION_LIMIT * (1.0 if driver == "random" else noise)
        observation, _, _, _, info = env.step(action)
        max_speed = max(max_speed, float(np.abs(env.data.qvel[:7]).max()))
        max_reading = max(max_reading, float(np.linalg.norm(observation["force"][:3])))
        finite = np.isfinite(observation["agent_pos"]).all() and np.isfinite(observation["force"]).all()
        unstable = info["unstable"] or not finite or max_speed > SPEED_LIMIT
        if unstable:
            break
    warnings = int(sum(env.data.warning[i].number for i in range(mujoco.mjtWarning.mjNWARNING)))
    return StressResult(env.task.name, variant, driver, seed, step, unstable, max_speed, max_reading, warnings)
