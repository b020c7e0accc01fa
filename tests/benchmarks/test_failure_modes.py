"""`benchmarks/failure_modes.py` sorts a cell's failed episodes by mode and refuses a cell without outcomes."""

import json
from pathlib import Path

import pytest
from script_loader import load_script

failure_modes = load_script(Path(__file__).parents[2] / "benchmarks" / "failure_modes.py")


def episode(seed: int, success: bool, peak: float, stroke: float) -> dict:
    return {"seed": seed, "success": success, "peak_force": peak, "max_stroke_fraction": stroke}


CELL = {
    "task": "press_pump",  # force limit 20 N
    "per_episode": [
        episode(1, True, 12.0, 1.0),
        episode(2, False, 20.5, 1.0),  # over the limit
        episode(3, False, 20.0, 0.5),  # at the limit is within it: pressed, short
        episode(4, False, 0.9, 0.0),  # never pressed
        episode(5, False, 1.5, 0.2),
    ],
}


def test_each_failure_gets_one_mode_with_its_seeds_and_mean_measure():
    summary = failure_modes.summarize(CELL, contact_n=2.0)
    assert (summary["task"], summary["episodes"], summary["successes"]) == ("press_pump", 5, 1)
    assert summary["failures"] == {
        "over_force_limit": {"episodes": 1, "seeds": [2], "mean_max_stroke_fraction": 1.0},
        "no_firm_contact": {"episodes": 2, "seeds": [4, 5], "mean_max_stroke_fraction": pytest.approx(0.1)},
        "short_of_goal": {"episodes": 1, "seeds": [3], "mean_max_stroke_fraction": 0.5},
    }
    assert failure_modes.summarize(CELL, contact_n=1.0)["failures"]["short_of_goal"]["seeds"] == [3, 5]
    with pytest.raises(ValueError, match=r"task 'peel_banana' is not one of the simulator's tasks \['insert_plug'"):
        failure_modes.summarize({**CELL, "task": "peel_banana"}, contact_n=2.0)


def test_the_cli_prints_every_file_and_refuses_one_without_per_episode_outcomes(tmp_path, capsys):
    good, old = tmp_path / "good.json", tmp_path / "old.json"
    good.write_text(json.dumps(CELL))
    old.write_text(json.dumps({"task": "press_pump", "successes": 3}))
    failure_modes.main([str(good), "--contact", "2"])
    report = json.loads(capsys.readouterr().out)
    assert report["contact_n"] == 2.0 and report[str(good)]["failures"]["over_force_limit"]["seeds"] == [2]
    with pytest.raises(SystemExit):
        failure_modes.main([str(good), str(old)])
    assert f"{old}: 'press_pump': the file has no 'per_episode' outcomes" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        failure_modes.main([str(good), "--contact", "0"])
    assert "--contact must be a force > 0 N, got 0.0" in capsys.readouterr().err
