"""Success of each task's scripted expert with and without the F/T sensor, over seeded episodes.

Prints JSON: per task and variant, for the force-guided expert and for the same expert ignoring
the sensor: successes, episodes, mean time to success, mean peak force. Seeds 0..N-1; cameras at
``--image-size`` px (rendering does not change the experts, which act on state and force).
``--variants all`` runs every variant of each task; ``--workers`` runs (task, variant) pairs in
parallel processes, one thread each.

    python benchmarks/sim_experts.py [--episodes 50] [--tasks insert_plug ...] [--variants default|all|NAME ...] [--workers 1]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from force_adapter_bench.machine import describe
from lerobot_env_forcesim import backend
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.experts import make_expert, run_episode
from lerobot_env_forcesim.tasks import TASKS


def evaluate(task: str, variant: str, episodes: int, image_size: int) -> dict:
    env = ForceSimEnv(task, variant=variant, image_size=image_size)
    results = {}
    for use_force in (True, False):
        expert = make_expert(task, use_force)
        infos = [run_episode(env, expert, seed) for seed in range(episodes)]
        wins = [i for i in infos if i["is_success"]]
        results["with_force" if use_force else "without_force"] = {
            "successes": len(wins),
            "episodes": episodes,
            "success_rate": len(wins) / episodes,
            "mean_time_s_of_successes": round(float(np.mean([i["time_s"] for i in wins])), 2) if wins else None,
            "mean_peak_force_n": round(float(np.mean([i["peak_force"] for i in infos])), 1),
            "unstable_episodes": sum(bool(i["unstable"]) for i in infos),
        }
    env.close()
    return results


def variants_of(task: str, requested: list[str]) -> list[str]:
    known = TASKS[task].variants()
    if "all" in requested:
        return list(known)
    if unknown := [v for v in requested if v not in known]:
        raise SystemExit(f"--variants: task {task!r} has variants {list(known)}, got {unknown}")
    return requested


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--tasks", nargs="+", default=sorted(TASKS), choices=sorted(TASKS))
    parser.add_argument("--variants", nargs="+", default=["default"], help="variant names, or 'all'")
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--workers", type=int, default=1, help="processes, one thread each")
    args = parser.parse_args()
    start = time.time()
    jobs = [(task, variant) for task in args.tasks for variant in variants_of(task, args.variants)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = pool.map(evaluate, *zip(*jobs), [args.episodes] * len(jobs), [args.image_size] * len(jobs))
        tasks: dict[str, dict] = {}
        for (task, variant), result in zip(jobs, results):
            tasks.setdefault(task, {})[variant] = result
    report = {
        "setup": f"seeds 0..{args.episodes - 1}, {args.image_size} px cameras, default SensorModel",
        "machine": {**describe(threads=args.workers), **backend()},
        "tasks": tasks,
        "wall_s": round(time.time() - start, 1),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
