"""press_pump_v1's outcomes by each episode's hidden stroke length: did a policy find the stop, or a depth?

Reads the per-episode outcomes of bench cells or reference files of ``press_pump_v1`` (``seed``,
``success``, ``peak_force``, ``max_stroke_fraction``), resets the simulator on each seed to read the
stroke it drew (no camera is rendered, nothing is stepped), and prints JSON: for each file and each
stroke bin (``--edges``, mm), the episodes, successes and failures by `failure_modes.py`'s modes. A
policy that presses to one depth whatever the stroke overloads the short strokes and leaves the long
ones unfinished, as the blind expert does; one that reads the force does not depend on the stroke.

    python benchmarks/stroke_outcomes.py <cell or reference .json> [...] [--edges 6 15 24 33 42]
"""

from __future__ import annotations

import argparse
import json
from itertools import pairwise
from pathlib import Path
from typing import Any

from failure_modes import CONTACT_N, MODES, failure_mode  # this folder's script: the same modes and threshold
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.tasks import TASKS
from lerobot_env_forcesim.tasks.press_pump_v1 import STROKES

TASK = "press_pump_v1"


def strokes_mm(seeds: list[int]) -> dict[int, float]:
    """The stroke length (mm) that ``reset(seed=s)`` draws, per seed."""
    env = ForceSimEnv(task=TASK, image_size=8, render_mode=None)
    drawn = {}
    for seed in seeds:
        env.reset(seed=seed)
        drawn[seed] = env.task.stroke * 1e3
    env.close()
    return drawn


def by_stroke(result: dict[str, Any], stroke_of: dict[int, float], edges: list[float]) -> list[dict[str, Any]]:
    """One row per bin [edges[i], edges[i + 1]) (the last bin closed): episodes, successes, failure modes."""
    if result.get("task") != TASK or "per_episode" not in result:
        raise ValueError(f"expected a {TASK!r} cell or reference with 'per_episode' outcomes, "
                         f"got task {result.get('task')!r} with keys {sorted(result)}")  # fmt: skip
    episodes, rows = result["per_episode"], []
    for low, high in pairwise(edges):
        top = high == edges[-1]  # the last bin holds its upper edge
        inside = [e for e in episodes if low <= stroke_of[e["seed"]] < high or top and stroke_of[e["seed"]] == high]
        failed = [failure_mode(e, TASKS[TASK].force_limit, CONTACT_N) for e in inside if not e["success"]]
        rows.append({"stroke_mm": [low, high], "episodes": len(inside),
                     "successes": sum(bool(e["success"]) for e in inside),
                     **{mode: failed.count(mode) for mode in MODES}})  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="+", type=Path, help=f"{TASK} bench cells or reference files")
    parser.add_argument("--edges", nargs="+", type=float, default=[6, 15, 24, 33, 42], help="stroke bins' edges, mm")
    args = parser.parse_args(argv)
    low, high = (s * 1e3 for s in STROKES)
    if len(args.edges) < 2 or args.edges != sorted(set(args.edges)) or args.edges[0] > low or args.edges[-1] < high:
        parser.error(f"--edges must be at least 2 increasing values covering the strokes' {low:g}-{high:g} mm, "
                     f"got {args.edges}")  # fmt: skip
    results = {path: json.loads(path.read_text()) for path in args.files}
    seeds = sorted({e["seed"] for r in results.values() for e in r.get("per_episode", [])})
    stroke_of = strokes_mm(seeds)
    report: dict[str, Any] = {"contact_n": CONTACT_N}
    for path, result in results.items():
        try:
            report[str(path)] = by_stroke(result, stroke_of, args.edges)
        except ValueError as error:
            parser.error(f"{path}: {error}")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
