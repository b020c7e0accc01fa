"""`TrainingRNG`: the randomness of each training step as a function of (seed, step, rank), checkpointed.

pi0 draws its flow-matching noise and time (and FVLMoE its router jitter) from torch's global
RNG. ``lerobot-train --resume=true`` restores that RNG from the checkpoint and then advances it
by creating a fresh data iterator, so a resumed run draws other noise than the uninterrupted run.
Seeding each training step from buffers in the policy's own state dict (saved with every
checkpoint, LoRA ones included) makes the resumed run continue exactly; the global RNG is forked
around the step, so nothing else sees a difference.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

RNG_ATTR = "training_rng"  # where a policy keeps it; its buffers are "training_rng.seed" / ".step"


class TrainingRNG(nn.Module):
    """Buffers ``seed`` (drawn from the global RNG when built) and ``step`` (training steps taken)."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("seed", torch.randint(0, 2**62, ()))
        self.register_buffer("step", torch.zeros((), dtype=torch.int64))

    @contextlib.contextmanager
    def fork(self) -> Iterator[None]:
        """Run the block with torch seeded from (seed, step, rank), then restore the RNG and count the step."""
        rank = dist.get_rank() if dist.is_available() and dist.is_initialized() else 0
        entropy = [int(self.seed), int(self.step), rank]
        seed = int(np.random.SeedSequence(entropy).generate_state(1, np.uint64)[0] >> 1)
        device = self.seed.device
        cuda = (
            [device.index if device.index is not None else torch.cuda.current_device()] if device.type == "cuda" else []
        )
        with torch.random.fork_rng(devices=cuda):
            torch.manual_seed(seed)
            yield
        self.step.add_(1)
