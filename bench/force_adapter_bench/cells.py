"""One evaluated cell's result: ``lerobot-eval``'s successes joined on seed with the simulator's metrics file.

``lerobot-eval`` keeps success and reward per episode (``eval_info.json``); the simulator's
metrics file (``--env.metrics_path``) has one line per finished episode, keyed by its seed, with
forces, time and the task's measures. The two must agree on the seeds and on success.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from .stats import wilson_interval

# (task, run, condition) -> that cell's result: what a plan's results folder holds, as the report reads it.
Cells = dict[tuple[str, str, str], dict[str, Any]]

# Per-episode measures averaged over a cell's episodes (those a task reports; others are absent).
TASK_MEASURES = ("insertion_depth_mm", "max_stroke_fraction", "wiped_fraction", "in_band_fraction")


def summarize_eval(eval_info: Path, metrics: Path, seeds: list[int]) -> dict[str, Any]:
    """The cell's figures from ``eval_info.json`` and the metrics file, for episodes with ``seeds``."""
    info = json.loads(eval_info.read_text())
    successes = [bool(s) for task in info["per_task"] for s in task["metrics"]["successes"]]
    if len(successes) != len(seeds):
        raise ValueError(f"{eval_info} has {len(successes)} episodes, expected {len(seeds)}")
    rows = _rows(metrics, seeds)
    disagree = [seed for seed, row, ok in zip(seeds, rows, successes) if bool(row["is_success"]) != ok]
    if disagree:
        raise ValueError(f"{metrics} and {eval_info} disagree on the success of seeds {disagree}")
    return _summary(rows, seeds)


def summarize_metrics(metrics: Path, seeds: list[int]) -> dict[str, Any]:
    """A cell's figures from the simulator's metrics file alone (a scripted expert's, say), for ``seeds``."""
    return _summary(_rows(metrics, seeds), seeds)


def _summary(rows: list[dict[str, Any]], seeds: list[int]) -> dict[str, Any]:
    """The figures of the episodes ``rows`` (the metrics lines of ``seeds``, in order)."""
    successes = [bool(row["is_success"]) for row in rows]
    n, k = len(rows), sum(successes)
    low, high = wilson_interval(k, n)
    won = [row for row in rows if row["is_success"]]
    summary = {
        "episodes": n,
        "successes": k,
        "success_rate": k / n,
        "wilson95": [low, high],
        "mean_contact_force": _mean(row["mean_contact_force"] for row in rows),
        "mean_peak_force": _mean(row["peak_force"] for row in rows),
        "max_peak_force": max(row["peak_force"] for row in rows),
        "time_to_success_s": _mean(row["time_s"] for row in won) if won else None,
        "unstable": sum(bool(row["unstable"]) for row in rows),
        "seeds": [seeds[0], seeds[-1]],
    }
    measures = [name for name in TASK_MEASURES if name in rows[0]]
    for name in measures:
        summary[name] = _mean(row[name] for row in rows)
    summary["per_episode"] = [  # for tests that pair policies on the same seeds
        {"seed": seed, "success": ok, "peak_force": row["peak_force"], **{name: row[name] for name in measures}}
        for seed, row, ok in zip(seeds, rows, successes)
    ]
    return summary


def _rows(metrics: Path, seeds: list[int]) -> list[dict[str, Any]]:
    episodes = read_metrics(metrics)
    missing = [seed for seed in seeds if seed not in episodes]
    if missing:
        raise ValueError(f"{metrics} has no line for seeds {missing}")
    return [episodes[seed] for seed in seeds]


def read_metrics(path: Path) -> dict[int, dict[str, Any]]:
    """seed -> the episode's line; a seed that appears twice keeps its first line (one episode per seed)."""
    episodes: dict[int, dict[str, Any]] = {}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as error:
            raise ValueError(f"{path}:{number} is not a JSON line: {error}") from error
        episodes.setdefault(row["seed"], row)
    return episodes


def _mean(values) -> float:
    values = list(values)
    return math.fsum(values) / len(values)


def rate(cell: dict[str, Any] | None) -> str:
    """A cell's success rate with its Wilson 95% interval, as a table shows it ("-": not evaluated)."""
    if cell is None:
        return "-"
    low, high = cell["wilson95"]
    return f"{100 * cell['success_rate']:.0f}% [{100 * low:.0f}-{100 * high:.0f}]"
