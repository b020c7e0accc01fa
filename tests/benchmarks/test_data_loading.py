"""`benchmarks/data_loading.py` records, decodes and prints its figures for both datasets."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[2] / "benchmarks" / "data_loading.py"


def test_the_data_loading_benchmark_times_both_datasets_and_the_update():
    done = subprocess.run([sys.executable, str(SCRIPT), "--episodes", "1", "--batches", "1"],
                          capture_output=True, text=True, timeout=600, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout)
    assert report["episodes"] == 1 and report["frames"] > 0 and report["batch_size"] == 16
    assert set(report["batch_load_s"]) == {"video_workers_0", "decoded_workers_0"} and report["update_s"] > 0
    for name, seconds in report["batch_load_s"].items():
        assert report["load_share_of_step"][name] == pytest.approx(seconds / (seconds + report["update_s"]), abs=1e-3)
    assert report["decoded_mb"] > 0 and report["video_mb"] > 0
