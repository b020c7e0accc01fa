"""`benchmarks/force_cue.py` labels the expert's pressing readings and scores a threshold on them."""

from pathlib import Path

import numpy as np
import pytest
from script_loader import load_script

force_cue = load_script(Path(__file__).parents[2] / "benchmarks" / "force_cue.py")


def test_the_best_threshold_scores_separable_overlapping_and_mixed_readings():
    at_stop = np.array([False, False, True, True])
    assert force_cue.best_balanced_accuracy(np.array([1.0, 2.0, 3.0, 4.0]), at_stop) == 1.0
    assert force_cue.best_balanced_accuracy(np.array([3.0, 4.0, 1.0, 2.0]), at_stop) == 0.5  # inverted: no rule helps
    # stroke 1, 3; stop 2, 4: "above 1.5" catches both stops and one stroke reading -> (1 + 1/2) / 2
    assert force_cue.best_balanced_accuracy(np.array([1.0, 3.0, 2.0, 4.0]), at_stop) == 0.75


def test_the_experts_pressing_readings_reach_the_stop_and_are_labelled_by_depth():
    readings, at_stop = force_cue.pressing_readings(range(50000, 50001), moved_mm=1.0, at_stop_mm=0.5)
    assert readings.shape == (len(at_stop), 6) and 0 < at_stop.sum() < len(at_stop)
    assert not at_stop[0]  # the first kept reading is 1 mm in, far from a stroke of at least 6 mm
    wider = force_cue.pressing_readings(range(50000, 50001), moved_mm=1.0, at_stop_mm=3.0)[1]
    assert wider.sum() > at_stop.sum()


def test_bad_arguments_are_refused_naming_them(capsys):
    with pytest.raises(SystemExit):
        force_cue.main(["--at-stop", "0"])
    assert "--at-stop > 0" in capsys.readouterr().err
