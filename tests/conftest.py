import atexit
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

# The tests' shared helpers (tests/helpers: offline assets, the CLI runner, a test env) import by name.
HELPERS = Path(__file__).parent / "helpers"
sys.path.insert(0, str(HELPERS))

# Offline by construction: nothing may come from the hub. The PaliGemma tokenizer pi0's and pi05's
# processors ask for is built locally into this cache (tests/helpers/offline_assets.py). A fresh cache
# and LeRobot home for each process (each pytest-xdist worker too): never the user's, never shared, and
# removed when the process exits.


def _scratch_folder(prefix: str) -> str:
    """A new temporary folder that is deleted when this process exits."""
    folder = tempfile.mkdtemp(prefix=prefix)
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


os.environ["HF_HUB_OFFLINE"] = "1"
os.environ["HF_HUB_CACHE"] = _scratch_folder("force-adapter-hub-")
os.environ["HF_LEROBOT_HOME"] = _scratch_folder("force-adapter-lerobot-")

import pytest
import torch

torch.set_num_threads(1)  # 2-core machines: torch's default threading oversubscribes


# Nothing the tests run may write into the work tree: run from a scratch folder (MuJoCo writes
# MUJOCO_LOG.TXT into the working folder on a warning), and fail the session if the tree changed.
ROOT = Path(__file__).parents[1]


def pytest_configure(config: pytest.Config) -> None:
    """Run from a scratch folder from before collection on, in case a module writes into the working folder
    at import time. A pytest-xdist controller stays put,
    since its workers start in its working folder and resolve the test paths from there; each worker then
    moves itself."""
    is_xdist_controller = bool(getattr(config.option, "numprocesses", None)) and not hasattr(config, "workerinput")
    if not is_xdist_controller:
        os.chdir(_scratch_folder("force-adapter-cwd-"))


def _tree_changes() -> set[str]:
    done = subprocess.run(
        ["git", "-C", str(ROOT), "status", "--porcelain"], capture_output=True, text=True, check=False
    )
    return set(done.stdout.splitlines()) if done.returncode == 0 else set()


_BEFORE = _tree_changes()


def pytest_sessionfinish(session, exitstatus):
    written = sorted(_tree_changes() - _BEFORE)
    if written:
        print(f"\nthe tests wrote into the work tree: {written}")
        session.exitstatus = 1
