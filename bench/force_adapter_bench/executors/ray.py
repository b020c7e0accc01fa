"""`RayExecutor`: each stage a Ray task on a cluster whose nodes share the run's folders.

A stage asks the cluster for what its kind needs (`Plan.resources`: CPUs, GPUs, memory), so as many
stages run at once as the resources allow. The tasks are our own stage function, sent the plan, the
folders and the stage as plain data; what comes back is a wall time. Resuming is the local run's:
every stage's work is resumable from what the shared folders hold, so a rerun after a node or driver
failure redoes only unfinished stages. The folder lock is the driver's (`ownership.exclusive_use`):
a second driver on the same folders is refused. A stage's subprocesses end with the Ray worker that
started them, so a killed node leaves no training writing beside its rerun.

Ray's processes listen on the cluster's network and trust each other (Ray's security model: run it
on a network you trust, with its token authentication); without ``--address`` the driver starts a
Ray instance of its own on this machine only.
"""

from __future__ import annotations

import socket
import time
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..layout import Layout
from ..plan import Plan
from ..processes import ProcessRunner, StageFailed, subprocess_env
from ..stages import Stage
from ..work import StageContext, run_stage
from .base import Executor

CONNECT_TIMEOUT_S = 5.0  # an address that does not answer in this time is refused at once
INTERRUPT_TIMEOUT_S = 60.0  # how long interrupted stages get to stop before their workers are killed
PROBE_FILE = ".ray-probe-"  # written by the driver in the output folder, read by every node
PROBE_TIMEOUT_S = 120.0  # how long every node gets to answer whether it sees the folders


def run_on_worker(plan: Plan, layout: Layout, stage: Stage, threads: int) -> float:
    """One stage's work on a Ray worker: the local run's work, its subprocesses tied to this worker. A Ctrl-C
    that Ray forwards (`ray.cancel`) interrupts the stage's subprocesses first."""
    runner = ProcessRunner(subprocess_env(threads), cwd=layout.output, die_with_parent=True)
    start = time.perf_counter()
    try:
        run_stage(StageContext(plan, layout, runner), stage)
    except KeyboardInterrupt:
        runner.interrupt()
        raise
    return time.perf_counter() - start


def sees_folders(folders: list[str], probe: str, expected: str) -> tuple[str, list[str]]:
    """On one node: the node's id, and those of ``folders`` it does not see holding the driver's probe."""
    import ray

    blind = []
    for folder in folders:
        try:
            seen = (Path(folder) / probe).read_text() == expected
        except OSError:
            seen = False
        blind += [] if seen else [folder]
    return ray.get_runtime_context().get_node_id(), blind


class RayExecutor(Executor):
    capacity = None  # Ray queues every ready stage until its resources are free

    def __init__(self, address: str | None = None, cpus: int | None = None, threads: int = 1, device: str = "cpu"):
        """``address``: a running cluster's head (``HOST:PORT``); None starts a Ray instance on this machine with
        ``cpus`` CPUs (None: all). ``threads``: torch threads of each stage's subprocesses."""
        self.address, self.cpus, self.threads, self.device = address, cpus, threads, device
        self._refs: dict[Any, Stage] = {}
        self._plan: Plan | None = None
        self._layout: Layout | None = None
        self._task: Any = None

    def start(self, plan: Plan, layout: Layout) -> None:
        import ray

        if self.address is not None:
            _check_reachable(self.address)
        if self.address is None:
            ray.init(num_cpus=self.cpus, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=self.address, log_to_driver=False)
        self._plan, self._layout, self._task = plan, layout, ray.remote(run_on_worker)
        _check_shared_folders(layout)

    def submit(self, stage: Stage) -> Any:
        resources = self._plan.resources_of(stage.kind, self.device)
        task = self._task.options(
            num_cpus=resources.cpus, num_gpus=resources.gpus, memory=resources.memory_bytes or None,
            max_retries=0, name=stage.name,
        )  # fmt: skip
        ref = task.remote(self._plan, self._layout, stage, self.threads)
        self._refs[ref] = stage
        return ref

    def collect(self, running: Sequence[Any]) -> list[tuple[Any, float | BaseException]]:
        import ray

        ended, _ = ray.wait(list(running), num_returns=1)
        outcomes = []
        for ref in ended:
            try:
                outcomes.append((ref, float(ray.get(ref))))
            except ray.exceptions.RayTaskError as error:  # the stage's own error, as raised on the worker
                cause = error.cause if isinstance(error.cause, Exception) else error
                outcomes.append((ref, cause))
            except ray.exceptions.RayError as error:  # a worker or node that died
                outcomes.append((ref, StageFailed(f"{self._refs[ref].name} did not finish on the cluster: {error}")))
        return outcomes

    def interrupt(self, running: Sequence[Any]) -> None:
        import ray

        if not running:
            return
        for ref in running:
            ray.cancel(ref)
        _, left = ray.wait(list(running), num_returns=len(running), timeout=INTERRUPT_TIMEOUT_S)
        for ref in left:
            ray.cancel(ref, force=True)

    def close(self) -> None:
        import ray

        if ray.is_initialized():
            ray.shutdown()


def _check_reachable(address: str) -> None:
    """Refuse an address that does not answer now, rather than let Ray retry for minutes."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--address must be HOST:PORT of a Ray cluster's head (its GCS port), got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise ValueError(f"no Ray cluster answers at --address {address} ({error}); start one with "
                         f"`ray start --head --port={port}` there, or leave --address out to run on this machine "
                         "alone") from None  # fmt: skip


def _check_shared_folders(layout: Layout) -> None:
    """Refuse a cluster on which some node does not see the run's output and results folders (the same
    folders: a probe the driver writes in each must be read back by every node)."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    folders = list(dict.fromkeys((layout.output, layout.results)))
    probe, expected = f"{PROBE_FILE}{uuid.uuid4().hex}", uuid.uuid4().hex
    for folder in folders:
        (folder / probe).write_text(expected)
    try:
        nodes = [node["NodeID"] for node in ray.nodes() if node["Alive"]]
        check = ray.remote(sees_folders)
        checks = [check.options(num_cpus=0, scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=False))
                  .remote([str(f) for f in folders], probe, expected) for node in nodes]  # fmt: skip
        try:
            answers = ray.get(checks, timeout=PROBE_TIMEOUT_S)
        except ray.exceptions.GetTimeoutError:
            raise ValueError(f"not every node of the Ray cluster answered within {PROBE_TIMEOUT_S:.0f} s whether it "
                             f"sees {layout.output}; check `ray status`") from None  # fmt: skip
        blind = {node: missing for node, missing in answers if missing}
    finally:
        for folder in folders:
            (folder / probe).unlink()
    if blind:
        missing = sorted({folder for found in blind.values() for folder in found})
        raise ValueError(f"{', '.join(missing)} not shared with every node of the Ray cluster: {len(blind)} of "
                         f"{len(nodes)} nodes do not see it; put --output and --results on storage every node "
                         "mounts at the same path")  # fmt: skip
