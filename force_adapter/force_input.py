"""Validation of the force reading a batch carries: no silent reshaping, casting or moving."""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor


def get_force(
    batch: Mapping[str, object],
    key: str,
    force_dim: int,
    batch_size: int,
    device: torch.device,
    steps: int | None = None,
) -> Tensor:
    """Return ``batch[key]`` as a [batch_size, force_dim] floating tensor on ``device`` (with ``steps``:
    [batch_size, steps, force_dim], a window of readings), or raise."""
    if key not in batch:
        raise KeyError(f"batch has no force key {key!r}; it has keys {sorted(batch)}")
    force = batch[key]
    expected = (batch_size, force_dim) if steps is None else (batch_size, steps, force_dim)
    if not isinstance(force, Tensor):
        shape = "[B, " + ("" if steps is None else f"{steps}, ") + f"{force_dim}]"
        raise TypeError(f"batch[{key!r}] must be a torch.Tensor of shape {shape}, got {type(force).__name__}")
    if tuple(force.shape) != expected:
        raise ValueError(f"batch[{key!r}] must have shape {list(expected)}, got {list(force.shape)}")
    if not force.is_floating_point():
        raise TypeError(f"batch[{key!r}] must be a floating-point tensor, got dtype {force.dtype}")
    if force.device != device:
        raise ValueError(f"batch[{key!r}] is on {force.device}, but the policy is on {device}")
    if not bool(torch.isfinite(force).all()):
        bad = (~torch.isfinite(force)).flatten(1).any(dim=1).nonzero().flatten().tolist()
        raise ValueError(f"batch[{key!r}] has non-finite values (NaN or inf) in samples {bad}")
    return force
