"""`benchmarks/flow_samples.py` starts and prints its figures for the paper plan's policy."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from script_loader import load_script

SCRIPT = Path(__file__).parents[2] / "benchmarks" / "flow_samples.py"


def test_the_flow_samples_benchmark_prints_a_row_per_count():
    done = subprocess.run([sys.executable, str(SCRIPT), "--samples", "1", "2", "--repeats", "1"],
                          capture_output=True, text=True, timeout=600, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout)
    assert report["plan"] == "paper" and report["batch_size"] == 16 and report["threads"] == 1
    assert [row["flow_samples"] for row in report["rows"]] == [1, 2] and report["parameters"] > 10**6
    assert report["fusion"] == "fvlmoe" and all(row["split_pass"] for row in report["rows"])
    one, two = report["rows"]
    assert two["per_sample_s"] == pytest.approx(two["step_s"] / 2, abs=1e-4) and one["step_vs_one_sample"] == 1.0
    assert two["step_vs_one_sample"] == pytest.approx(two["step_s"] / one["step_s"], abs=2e-3)


def test_with_fusion_none_and_one_sample_the_benchmark_times_lerobots_joint_pass(capsys):
    """The base the split pass is compared with: no adapter and one draw keep LeRobot's own pass."""
    load_script(SCRIPT).main(["--plan", "demo", "--samples", "1", "2", "--fusion", "none", "--repeats", "1"])
    report = json.loads(capsys.readouterr().out)
    assert report["fusion"] == "none" and report["plan"] == "demo"
    assert [(row["flow_samples"], row["split_pass"]) for row in report["rows"]] == [(1, False), (2, True)]
