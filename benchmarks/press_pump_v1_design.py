"""Does press_pump_v1 need the force, and can a chunked policy that reads it succeed?

On validation seeds (50000.. by default; no camera is rendered: the experts act on state and force),
prints JSON with the success and peak force of: the force-guided expert; the blind expert pressing to
each ``--depths`` (m below the seen head top; the expert's BLIND_DEPTH is the best of the default sweep);
and a memoryless rule standing for a policy that executes R actions of a chunk before it reads the force
again (``--chunks``): it presses like the expert and, only every R steps, lets go if the force is above
``--release-n`` (above the spring's push, 1.8-2.8 N over the stroke). One thread.

    python benchmarks/press_pump_v1_design.py [--episodes 50] [--seed 50000]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from force_adapter_bench.machine import describe
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.experts import Expert, PressPumpV1Expert, make_expert, run_episode

TASK = "press_pump_v1"


class ChunkedForceRule(PressPumpV1Expert):
    """Presses ``STEP`` a step; every ``chunk`` steps of pressing, lets go if the force exceeds ``release_n``."""

    def __init__(self, chunk: int, release_n: float) -> None:
        super().__init__(use_force=True)
        self.chunk, self.release_n = chunk, release_n

    def plan(self, tcp: np.ndarray, force: np.ndarray) -> np.ndarray:
        if self.phase == "press":
            if self.steps_in_phase % self.chunk or force[2] <= self.release_n:
                return self.setpoint + np.array([0, 0, -self.STEP])
            self.go("release")
        return super().plan(tcp, force)


def blind_at(depth: float) -> Expert:
    expert = make_expert(TASK, use_force=False)
    expert.BLIND_DEPTH = depth
    return expert


def measure(env: ForceSimEnv, expert: Expert, seeds: range) -> dict:
    infos = [run_episode(env, expert, seed) for seed in seeds]
    peaks = [info["peak_force"] for info in infos]
    return {
        "successes": sum(bool(info["is_success"]) for info in infos),
        "episodes": len(infos),
        "peak_force_n_median": round(float(np.median(peaks)), 2),
        "peak_force_n_max": round(float(np.max(peaks)), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=50000, help="the first seed (50000: the plans' validation seeds)")
    parser.add_argument("--depths", type=float, nargs="+", default=[0.016, 0.020, 0.024, 0.028, 0.032])
    parser.add_argument("--chunks", type=int, nargs="+", default=[5, 10])
    parser.add_argument("--release-n", type=float, default=2.9)
    args = parser.parse_args()
    start, seeds = time.time(), range(args.seed, args.seed + args.episodes)
    env = ForceSimEnv(TASK, cameras=())
    report = {
        "setup": f"{TASK}, seeds {seeds.start}..{seeds.stop - 1}, no cameras, default SensorModel, 1 thread",
        "machine": describe(threads=1),
        "force_limit_n": env.task.force_limit,
        "expert": measure(env, make_expert(TASK), seeds),
        "blind_expert": {f"{depth:.3f}": measure(env, blind_at(depth), seeds) for depth in args.depths},
        "chunked_force_rule": {
            str(chunk): measure(env, ChunkedForceRule(chunk, args.release_n), seeds) for chunk in args.chunks
        },
    }
    env.close()
    report["wall_s"] = round(time.time() - start, 1)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
