"""forcesim speed on one core: control steps a second with two cameras, and recorded episodes a minute.

Prints JSON. ``steps_per_s``: ``env.step`` (25 physics steps with the impedance controller, then
both cameras rendered) while each task's expert works, after a warm-up, at 128 and 224 px.
``render_ms_two_cameras``: rendering alone (the insert_plug scene). ``record_episodes_per_min``:
`forcesim-record` of each task's expert to a temporary dataset (videos encoded), including failed
attempts. Run with ``OMP_NUM_THREADS=1``; ``MUJOCO_GL=egl``.

    OMP_NUM_THREADS=1 python benchmarks/sim_speed.py [--steps 600] [--episodes 3]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from force_adapter_bench.machine import describe
from lerobot_env_forcesim import backend
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.experts import make_expert
from lerobot_env_forcesim.record import record
from lerobot_env_forcesim.tasks import TASKS


def steps_per_second(task: str, image_size: int, steps: int) -> float:
    env = ForceSimEnv(task, image_size=image_size)
    expert = make_expert(task)
    observation, _ = env.reset(seed=0)
    expert.reset(env, observation)
    for _ in range(10):
        observation, *_ = env.step(expert.act(observation))
    start, done = time.perf_counter(), 0
    while done < steps:
        observation, _, terminated, _, _ = env.step(expert.act(observation))
        done += 1
        if terminated:
            observation, _ = env.reset(seed=done)
            expert.reset(env, observation)
    rate = steps / (time.perf_counter() - start)
    env.close()
    return round(rate, 1)


def render_ms(image_size: int, repeats: int = 200) -> float:
    """Milliseconds to render both cameras of the insert_plug scene (the Panda, the socket)."""
    env = ForceSimEnv("insert_plug", image_size=image_size)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(repeats):
        env.render_cameras()
    elapsed = (time.perf_counter() - start) / repeats
    env.close()
    return round(elapsed * 1000, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args()
    report = {
        "machine": {**describe(threads=1), **backend()},
        "steps_per_s": {
            task: {f"{size}px": steps_per_second(task, size, args.steps) for size in (128, 224)}
            for task in sorted(TASKS)
        },
        "render_ms_two_cameras": {f"{size}px": render_ms(size) for size in (128, 224)},
        "record_episodes_per_min": {},
    }
    with tempfile.TemporaryDirectory() as folder:
        for task in sorted(TASKS):
            start = time.perf_counter()
            dataset, _ = record(task, args.episodes, Path(folder) / task, progress=False)
            minutes = (time.perf_counter() - start) / 60
            report["record_episodes_per_min"][task] = round(dataset.meta.total_episodes / minutes, 1)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
