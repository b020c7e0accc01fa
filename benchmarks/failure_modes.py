"""Why a cell's episodes failed: above the task's force limit, never in firm contact, or short of the goal.

Reads the per-episode outcomes of bench cells or of the scripted experts' reference files (both keep
``seed``, ``success``, ``peak_force`` and the task's measure) and prints JSON: for each file its task,
episodes and successes, and its failures by mode, each with its seeds and the mean of the task measure.
A failure is ``over_force_limit`` when its peak force exceeds the task's limit (which fails an episode
by itself), else ``no_firm_contact`` when its peak stays under ``--contact`` newtons (it never pressed
firmly: the reading at rest peaks near 1 N), else ``short_of_goal`` (it pressed, within the limit,
without finishing the task). Reads files only; no simulation, no threads.

    python benchmarks/failure_modes.py <cell or reference .json> [...] [--contact 2.0]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from lerobot_env_forcesim.tasks import TASKS

OUTCOME_KEYS = {"seed", "success", "peak_force"}
MODES = ("over_force_limit", "no_firm_contact", "short_of_goal")
CONTACT_N = 2.0  # N: the default peak under which a failed episode never pressed firmly


def failure_mode(episode: dict[str, Any], force_limit: float, contact_n: float) -> str:
    """The mode of one failed episode."""
    if episode["peak_force"] > force_limit:
        return "over_force_limit"
    return "no_firm_contact" if episode["peak_force"] < contact_n else "short_of_goal"


def summarize(result: dict[str, Any], contact_n: float) -> dict[str, Any]:
    """A cell's or reference's successes and failures by mode (seeds, mean task measure)."""
    if "per_episode" not in result:
        raise ValueError(f"{result.get('task')!r}: the file has no 'per_episode' outcomes (a cell made before them)")
    task = result["task"]
    if task not in TASKS:
        raise ValueError(f"task {task!r} is not one of the simulator's tasks {sorted(TASKS)}")
    episodes = result["per_episode"]
    measures = sorted(set(episodes[0]) - OUTCOME_KEYS) if episodes else []
    modes: dict[str, list[dict[str, Any]]] = {mode: [] for mode in MODES}
    for episode in episodes:
        if not episode["success"]:
            modes[failure_mode(episode, TASKS[task].force_limit, contact_n)].append(episode)
    return {
        "task": task,
        "episodes": len(episodes),
        "successes": sum(bool(e["success"]) for e in episodes),
        "failures": {
            mode: {
                "episodes": len(failed),
                "seeds": [e["seed"] for e in failed],
                **{f"mean_{key}": sum(e[key] for e in failed) / len(failed) for key in measures if failed},
            }
            for mode, failed in modes.items()
        },
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="+", type=Path, help="bench cells or reference files")
    parser.add_argument("--contact", type=float, default=CONTACT_N, help="N: a peak under it never pressed")
    args = parser.parse_args(argv)
    if not args.contact > 0:
        parser.error(f"--contact must be a force > 0 N, got {args.contact}")
    report = {"contact_n": args.contact}
    for path in args.files:
        try:
            report[str(path)] = summarize(json.loads(path.read_text()), args.contact)
        except ValueError as error:
            parser.error(f"{path}: {error}")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
