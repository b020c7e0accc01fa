"""``forcesim-expert``: a task's scripted expert run on chosen seeds, as a reference for trained policies.

    forcesim-expert --task press_pump --seed 100000 --episodes 50 --metrics-path expert.jsonl [--blind]

Episode ``i`` uses seed ``seed + i``, as ``lerobot-eval --seed`` does for a policy, so the expert meets
the scenes the policies met. Each episode's line in ``--metrics-path`` is the one the env writes under
``lerobot-eval`` (``--env.metrics_path``): success, forces and the task's measures, keyed by seed.
``--blind`` runs the same expert ignoring its force sensor (what a policy that does not use the force
can at best learn from these demonstrations). The cameras are not rendered: the expert reads the
simulator's state, and rendering changes nothing the physics does.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from .env import ForceSimEnv
from .experts import make_expert, run_episode
from .tasks import TASKS


def run_expert(
    task: str, seed: int, episodes: int, metrics_path: Path, use_force: bool = True, variant: str = "default"
) -> int:
    """Run the expert on seeds ``seed`` .. ``seed + episodes - 1``; returns its successes."""
    env = ForceSimEnv(task, variant=variant, cameras=(), metrics_path=metrics_path)
    expert = make_expert(task, use_force=use_force)
    try:
        return sum(bool(run_episode(env, expert, seed + i)["is_success"]) for i in tqdm(range(episodes), desc=task))
    finally:
        env.close()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="forcesim-expert", description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True, choices=sorted(TASKS))
    parser.add_argument("--seed", type=int, required=True, help="the first episode's seed")
    parser.add_argument("--episodes", type=int, required=True)
    parser.add_argument("--metrics-path", type=Path, required=True, help="a new JSON-lines file, one line an episode")
    parser.add_argument("--blind", action="store_true", help="the expert ignores its force sensor")
    parser.add_argument("--variant", default="default")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.seed < 0:
        parser.error(f"--episodes must be >= 1 and --seed >= 0, got {args.episodes} and {args.seed}")
    if args.metrics_path.exists():
        parser.error(f"--metrics-path {args.metrics_path} exists: give a new file (lines are appended)")
    args.metrics_path.parent.mkdir(parents=True, exist_ok=True)
    successes = run_expert(args.task, args.seed, args.episodes, args.metrics_path, not args.blind, args.variant)
    print(f"{'blind' if args.blind else 'force-guided'} expert on {args.task}: {successes}/{args.episodes} succeeded")
    return 0


if __name__ == "__main__":
    sys.exit(main())
