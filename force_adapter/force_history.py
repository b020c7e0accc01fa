"""`ForceHistory`: the last K force readings of a policy at inference, one pushed per control step.

Training batches carry the window (the dataset's ``<force_key>_history``, made by
``force-adapter-force-windows``); a policy running in closed loop gets one reading at a time, so it
keeps the window itself. The first reading after a reset fills the whole window, as the dataset's
windows repeat an episode's first reading before it starts.

Shapes: ``b`` batch (parallel environments), ``K`` readings, ``f`` force size.
"""

from __future__ import annotations

import torch
from torch import Tensor


class ForceHistory:
    """A rolling window [b, K, f] of readings, the newest last."""

    def __init__(self, steps: int) -> None:
        if steps < 1:
            raise ValueError(f"a force history holds at least 1 reading, got {steps}")
        self.steps = steps
        self.window: Tensor | None = None

    def reset(self) -> None:
        """Forget every reading (a new episode)."""
        self.window = None

    def push(self, reading: Tensor) -> Tensor:
        """Add ``reading`` [b, f] as the newest and return the window [b, K, f]."""
        if reading.ndim != 2:
            raise ValueError(f"a force reading pushed into the history must be [B, f], got {list(reading.shape)}")
        if self.window is None:
            self.window = reading[:, None].expand(-1, self.steps, -1).clone()
            return self.window
        if self.window.shape[0] != reading.shape[0] or self.window.shape[2] != reading.shape[1]:
            raise ValueError(
                f"a reading of shape {list(reading.shape)} cannot join a history of {list(self.window.shape)}; "
                "reset the policy (policy.reset()) when the number of environments changes"
            )
        self.window = torch.cat([self.window[:, 1:], reading[:, None].to(self.window)], dim=1)
        return self.window
