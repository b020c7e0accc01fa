"""``lerobot-train`` for the tests' ``accelerate launch`` runs on CPU, without gloo's teardown deadlock.

LeRobot's training ends with a barrier, then ``destroy_process_group``; the DDP reducer then holds the
last reference to the gloo process group, and frees it when ``train`` returns. With torch 2.11 that
free runs with the GIL held and joins gloo's worker thread, which may still be freeing the barrier's
tensors and needs the GIL: the rank hangs after its run is done (once in 5 CI runs, and once in 9
runs of the two DDP tests side by side here; pytorch/pytorch#56297 is the upstream audit of such
destructors). Here each destroyed group is kept alive to the end and the process leaves with
``os._exit``, so that destructor never runs. Everything before that is LeRobot's ``lerobot-train``
unchanged.
"""

from __future__ import annotations

import logging
import os
import sys

import torch.distributed as dist
from lerobot.scripts.lerobot_train import main

_destroy = dist.destroy_process_group
_kept: list[dist.ProcessGroup] = []


def _destroy_keeping_it_alive(group: dist.ProcessGroup | None = None) -> None:
    _kept.append(group if group is not None else dist.distributed_c10d._get_default_group())
    _destroy(group)


if __name__ == "__main__":
    dist.destroy_process_group = _destroy_keeping_it_alive
    main()
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
