"""Running LeRobot's (and our) console scripts as a user would: a subprocess with the helpers importable."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
HELPERS = Path(__file__).parent


def run(args: list[str], cwd: Path, expect_ok: bool = True) -> str:
    """Run ``args`` (one thread, ``force_test_env`` discoverable); its output, or AssertionError naming the failure."""
    path = f"{HELPERS}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": path}
    done = subprocess.run(args, check=False, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    if expect_ok and done.returncode != 0:
        raise AssertionError(f"{' '.join(args[:3])} failed ({done.returncode}):\n{log[-4000:]}")
    if not expect_ok and done.returncode == 0:
        raise AssertionError(f"{' '.join(args[:3])} unexpectedly succeeded")
    return log
