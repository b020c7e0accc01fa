"""`benchmarks/stroke_outcomes.py` bins press_pump_v1's episodes by the stroke each seed draws."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from script_loader import load_script

BENCHMARKS = Path(__file__).parents[2] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))  # the script imports its folder's failure_modes.py, as when run
stroke_outcomes = load_script(BENCHMARKS / "stroke_outcomes.py")
sys.path.remove(str(BENCHMARKS))


def episode(seed: int, success: bool, peak: float) -> dict:
    return {"seed": seed, "success": success, "peak_force": peak, "max_stroke_fraction": 1.0}


CELL = {"task": "press_pump_v1", "per_episode": [
    episode(1, False, 7.5),  # 8 mm: over the 7 N limit
    episode(2, True, 3.0),  # 14.99 mm
    episode(3, False, 1.0),  # 15 mm: never pressed, the next bin
    episode(4, False, 5.0),  # 42 mm: the last bin is closed; pressed, short of the goal
]}  # fmt: skip
STROKES = {1: 8.0, 2: 14.99, 3: 15.0, 4: 42.0}


def test_episodes_fall_in_their_stroke_bins_with_their_failure_modes():
    rows = stroke_outcomes.by_stroke(CELL, STROKES, [6, 15, 42])
    assert rows == [
        {"stroke_mm": [6, 15], "episodes": 2, "successes": 1,
         "over_force_limit": 1, "no_firm_contact": 0, "short_of_goal": 0},
        {"stroke_mm": [15, 42], "episodes": 2, "successes": 0,
         "over_force_limit": 0, "no_firm_contact": 1, "short_of_goal": 1},
    ]  # fmt: skip
    with pytest.raises(ValueError, match=r"expected a 'press_pump_v1' cell .* got task 'press_pump'"):
        stroke_outcomes.by_stroke({**CELL, "task": "press_pump"}, STROKES, [6, 42])


def test_the_strokes_are_the_tasks_draws_for_the_seeds():
    drawn = stroke_outcomes.strokes_mm([50000, 50001, 50000])
    assert set(drawn) == {50000, 50001} and all(6 <= mm <= 42 for mm in drawn.values())
    assert drawn[50000] != drawn[50001] and stroke_outcomes.strokes_mm([50000]) == {50000: drawn[50000]}


def test_the_cli_prints_each_files_bins_and_refuses_edges_not_covering_the_strokes(tmp_path):
    cell = tmp_path / "cell.json"
    cell.write_text(json.dumps({"task": "press_pump_v1", "per_episode": [episode(50000, True, 3.0)]}))
    run = [sys.executable, str(BENCHMARKS / "stroke_outcomes.py"), str(cell)]
    done = subprocess.run(run, capture_output=True, text=True, timeout=300, check=True)
    rows = json.loads(done.stdout)[str(cell)]
    assert [r["stroke_mm"] for r in rows] == [[6, 15], [15, 24], [24, 33], [33, 42]]
    assert sum(r["episodes"] for r in rows) == 1 and sum(r["successes"] for r in rows) == 1
    refused = subprocess.run([*run, "--edges", "10", "42"], capture_output=True, text=True, timeout=300, check=False)
    assert refused.returncode == 2 and "--edges must be at least 2 increasing values covering" in refused.stderr
