"""Success of each task's scripted expert with and without the F/T sensor, over seeded episodes.

Prints JSON: per task (and variant), for the force-guided expert and for the same expert ignoring
the sensor: successes, episodes, mean time to success, mean peak force. Seeds 0..N-1; cameras at
``--image-size`` px (rendering does not change the experts, which act on state and force).

    python benchmarks/sim_experts.py [--episodes 50] [--tasks insert_plug press_pump wipe_board] [--variant default]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from lerobot_env_forcesim import backend
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.experts import make_expert, run_episode
from lerobot_env_forcesim.tasks import TASKS
from machine import describe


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--tasks", nargs="+", default=sorted(TASKS), choices=sorted(TASKS))
    parser.add_argument("--variant", default="default")
    parser.add_argument("--image-size", type=int, default=128)
    args = parser.parse_args()
    start = time.time()
    report = {
        "setup": f"seeds 0..{args.episodes - 1}, variant {args.variant}, {args.image_size} px cameras, default SensorModel",
        "machine": {**describe(threads=1), **backend()},
        "tasks": {task: evaluate(task, args.variant, args.episodes, args.image_size) for task in args.tasks},
    }
    report["wall_s"] = round(time.time() - start, 1)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
