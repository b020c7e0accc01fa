"""Validation of the force reading a batch carries: no silent reshaping, casting or moving."""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor


def get_force(batch: Mapping[str, object], key: str, force_dim: int, batch_size: int, device: torch.device) -> Tensor:
    """Return ``batch[key]`` as a [batch_size, force_dim] floating tensor on ``device``, or raise."""
    if key not in batch:
        raise KeyError(f"batch has no force key {key!r}; it has keys {sorted(batch)}")
    force = batch[key]
    if not isinstance(force, Tensor):
        raise TypeError(f"batch[{key!r}] must be a torch.Tensor of shape [B, {force_dim}], got {type(force).__name__}")
    expected = (batch_size, force_dim)
    if tuple(force.shape) != expected:
        raise ValueError(f"batch[{key!r}] must have shape {list(expected)}, got {list(force.shape)}")
    if not force.is_floating_point():
        raise TypeError(f"batch[{key!r}] must be a floating-point tensor, got dtype {force.dtype}")
    if force.device != device:
        raise ValueError(f"batch[{key!r}] is on {force.device}, but the policy is on {device}")
    if not bool(torch.isfinite(force).all()):
        bad = (~torch.isfinite(force)).any(dim=1).nonzero().flatten().tolist()
        raise ValueError(f"batch[{key!r}] has non-finite values (NaN or inf) in samples {bad}")
    return force
