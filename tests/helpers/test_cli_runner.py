"""The CLI runner the integration tests share: a stuck run fails with its stacks and leaves nothing behind."""

from __future__ import annotations

import os
import sys
import time

import pytest
from cli import run


def test_a_run_past_its_time_fails_with_where_it_was_stuck_and_leaves_no_process(tmp_path):
    pid_file = tmp_path / "child.pid"
    stuck = (
        "import subprocess, sys, time\n"
        "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
        f"open({str(pid_file)!r}, 'w').write(str(child.pid))\n"
        "def wait_for_the_peer():\n"
        "    time.sleep(600)\n"
        "wait_for_the_peer()\n"
    )
    start = time.monotonic()
    with pytest.raises(AssertionError, match="still ran after 3 s") as failure:
        run([sys.executable, "-c", stuck], tmp_path, timeout_s=3)
    assert time.monotonic() - start < 30
    assert "wait_for_the_peer" in str(failure.value)  # the faulthandler dump of the stuck process
    child = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):  # the grandchild went with its group
        for _ in range(50):
            os.kill(child, 0)
            time.sleep(0.1)
