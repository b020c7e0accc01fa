"""`benchmarks/latency.py` starts and prints its figures (at the tiny size on the CPU, eager only here:
the compiled runs are the same code path with ``compile_model=True``, minutes of inductor on a CPU)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[2] / "benchmarks" / "latency.py"


@pytest.mark.parametrize("host", ["pi0", "smolvla"])
def test_the_latency_benchmark_runs_at_the_tiny_size_and_prints_its_json(host):
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--host", host, "--size", "tiny", "--device", "cpu", "--dtype", "float32",
         "--repeats", "1", "--warmup", "1", "--no-compile"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout)
    assert report["host"] == host and report["device"] == "cpu" and report["compile_mode"] is None
    assert set(report["runs"]) == {"base_eager", "wrapped_eager"} and report["versions"]["lerobot"]
    for run in report["runs"].values():
        assert run["chunk_ms"] > 0 and run["train_step_ms"] > 0 and run["first_calls_s"] > 0
    assert report["wrapped_minus_base_eager_ms"] == pytest.approx(
        report["runs"]["wrapped_eager"]["chunk_ms"] - report["runs"]["base_eager"]["chunk_ms"]
    )
