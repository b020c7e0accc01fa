"""What a benchmark ran on, for its JSON report: the bench's results and the scripts in ``benchmarks/``."""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path

STACK = ("lerobot", "transformers", "torch")  # the packages whose versions a result depends on


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else ``platform.processor()``."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def describe(threads: int) -> dict:
    """CPU model, cores on the machine and the threads the benchmark used."""
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "threads": threads, "python": platform.python_version()}


def stack_versions() -> dict[str, str]:
    """The installed versions of the packages a trained and evaluated policy depends on."""
    return {name: metadata.version(name) for name in STACK}
