"""forcesim stability: randomized stress episodes per task, counting any that go non-finite or blow up.

Prints JSON per task: episodes (seeds 0..N-1, each drawing a variant and a driver, see
``lerobot_env_forcesim.stress``), unstable episodes, MuJoCo warnings, the largest joint speed and
F/T reading seen, control steps simulated. Cameras are off (rendering does not touch the physics).

    OMP_NUM_THREADS=1 python benchmarks/sim_stability.py [--episodes 500] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from force_adapter_bench.machine import describe
from lerobot_env_forcesim import backend
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.stress import stress_episode
from lerobot_env_forcesim.tasks import TASKS


def run_seeds(task: str, seeds: list[int]) -> list[dict]:
    envs = {v: ForceSimEnv(task, variant=v, cameras=(), render_mode=None) for v in TASKS[task].variants()}
    return [stress_episode(envs, seed).as_dict() for seed in seeds]


def summarize(results: list[dict]) -> dict:
    return {
        "episodes": len(results),
        "unstable_episodes": sum(r["unstable"] for r in results),
        "unstable_seeds": [r["seed"] for r in results if r["unstable"]],
        "episodes_with_solver_warnings": sum(r["solver_warnings"] > 0 for r in results),
        "max_joint_speed_rad_s": round(max(r["max_joint_speed"] for r in results), 2),
        "max_reading_n": round(max(r["max_reading_n"] for r in results), 1),
        "control_steps": sum(r["steps"] for r in results),
        "drivers": dict(Counter(r["driver"] for r in results)),
        "variants": dict(Counter(r["variant"] for r in results)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--tasks", nargs="+", default=sorted(TASKS), choices=sorted(TASKS))
    parser.add_argument("--workers", type=int, default=1, help="processes, one thread each")
    args = parser.parse_args()
    start = time.time()
    chunks = [(task, list(range(i, args.episodes, args.workers))) for task in args.tasks for i in range(args.workers)]
    with ProcessPoolExecutor(args.workers) as pool:
        outputs = list(pool.map(run_seeds, *zip(*chunks)))
    by_task: dict[str, list[dict]] = {task: [] for task in args.tasks}
    for (task, _), results in zip(chunks, outputs):
        by_task[task] += results
    report = {
        "machine": {**describe(threads=args.workers), **backend()},
        "tasks": {task: summarize(results) for task, results in by_task.items()},
        "wall_s": round(time.time() - start, 1),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
