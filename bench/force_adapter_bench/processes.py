"""The stages' subprocesses: run with their output in the stage's log, interrupted together on Ctrl-C.

A stage's commands run in sessions of their own, so that one Ctrl-C in the terminal reaches the
bench only, which forwards it once; each leaves what it finished (checkpoints, datasets).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when the thread that started it ends


class StageFailed(RuntimeError):
    """A stage's work did not produce what it must; the message names its log."""


class Terminated(KeyboardInterrupt):
    """A SIGTERM or SIGHUP (a timeout, a closed terminal, a session that ends), taken as a Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def terminations_interrupt() -> Iterator[None]:
    """Within it, SIGTERM and SIGHUP interrupt the run as Ctrl-C does. The stages' subprocesses run in
    sessions of their own (so that one Ctrl-C is forwarded once), so a run killed by these signals left
    its lerobot-train running: it went on writing checkpoints beside the rerun's resumed training."""

    def terminate(signum: int, frame: object) -> None:
        raise Terminated(signum)

    previous = {signum: signal.signal(signum, terminate) for signum in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@dataclass
class ProcessRunner:
    """Runs the subprocesses of stages; remembers them so that Ctrl-C can interrupt them all."""

    env: dict[str, str]
    cwd: Path | None = None  # the run's output folder: whatever a tool drops in its working folder stays there
    keep_fds: tuple[int, ...] = ()  # open in every subprocess: the run's folder lock (`exclusive_use`)
    # end each subprocess with this process (on a cluster's worker, which may be killed outright: a training
    # left running would write checkpoints beside its rerun)
    die_with_parent: bool = False
    _running: set[subprocess.Popen] = field(default_factory=set)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def run(self, argv: Sequence[str], log: Path) -> None:
        """Run ``argv`` with its output appended to ``log``; raise StageFailed naming the log if it fails."""
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a") as out:
            out.write(f"$ {' '.join(argv)}\n")
            out.flush()
            # A new session: a Ctrl-C in the terminal reaches this process only, which forwards it.
            process = subprocess.Popen(
                argv,
                stdout=out,
                stderr=subprocess.STDOUT,
                env=self.env,
                cwd=self.cwd,
                start_new_session=True,
                pass_fds=self.keep_fds,
                # one libc call through a handle loaded before the fork: safe in a child of a threaded process
                preexec_fn=_die_with_parent if self.die_with_parent else None,  # noqa: PLW1509
            )
            with self._lock:
                self._running.add(process)
            try:
                code = process.wait()
            finally:
                with self._lock:
                    self._running.discard(process)
        if code != 0:
            raise StageFailed(f"{Path(argv[0]).name} exited with {code}; see {log}")

    def interrupt(self) -> None:
        with self._lock:
            running = list(self._running)
        for process in running:
            process.send_signal(signal.SIGINT)
        for process in running:
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()


_LIBC = ctypes.CDLL(None, use_errno=True)


def _die_with_parent() -> None:
    """In the child, before it runs its command: be killed when the process that started it ends."""
    _LIBC.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def subprocess_env(threads: int = 1) -> dict[str, str]:
    """The environment of every subprocess: offline, ``threads`` torch threads, no PEFT version warning."""
    env = dict(os.environ)
    env.update({
        "OMP_NUM_THREADS": str(threads), "HF_HUB_OFFLINE": "1", "PYTHONUNBUFFERED": "1",
    })  # fmt: skip
    return env
