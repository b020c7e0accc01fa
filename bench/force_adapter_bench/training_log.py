"""A training's loss curve, read back from its ``lerobot-train`` log (the bench's log of the stage).

LeRobot prints ``step:<n> ... loss:<x>`` every ``log_freq`` steps, with the step rounded for reading
(``step:1K`` from 1,000 to 1,499), so a line's step is counted instead: a segment of the log starts at
the bench's ``$ <command>`` line, at step 0 for a fresh training or at the step of the checkpoint a
``--resume`` names, and its k-th metrics line is at ``start + k * log_freq``. Where a segment was cut
off and trained again, the later segment's losses stand.
"""

from __future__ import annotations

import re
from pathlib import Path

_RESUMED = re.compile(r"--config_path=\S*/checkpoints/(\d+)/pretrained_model/")
_METRICS = re.compile(r"\bstep:(\S+) .*\bloss:([0-9.eE+-]+|nan|inf)")


def losses(log: Path, log_freq: int) -> list[tuple[int, float]]:
    """(step, training loss) at every logged step, in order; [] if the log is gone or a printed step
    disagrees with the counted one (a log this reading does not understand gives no curve, not a wrong one)."""
    if not log.is_file():
        return []
    found: dict[int, float] = {}
    step = None
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("$ "):  # the bench's record of a command: a training segment starts
            resumed = _RESUMED.search(line)
            step = int(resumed.group(1)) if resumed else 0
            continue
        metrics = _METRICS.search(line)
        if metrics is None or step is None:
            continue
        step += log_freq
        printed = metrics.group(1)
        if printed.isdigit() and int(printed) != step:
            return []
        found[step] = float(metrics.group(2))
    return sorted(found.items())
