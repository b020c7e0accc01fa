"""`make_pi0_force_pre_post_processors`: pi0's processors, with the force normalized too.

pi0's pipeline normalizes every input feature by its type's mode; `PI0ForceConfig` types the
force ``ENV`` and maps that type to ``force_normalization``, so the same steps normalize the force
with the dataset's statistics. This factory checks that those statistics are there.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.configs.types import NormalizationMode
from lerobot.policies.pi0.processor_pi0 import make_pi0_pre_post_processors
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from .configuration_pi0_force import PI0ForceConfig

REQUIRED_STATS = {
    NormalizationMode.MEAN_STD: ("mean", "std"),
    NormalizationMode.MIN_MAX: ("min", "max"),
    NormalizationMode.QUANTILES: ("q01", "q99"),
    NormalizationMode.QUANTILE10: ("q10", "q90"),
    NormalizationMode.IDENTITY: (),
}


def make_pi0_force_pre_post_processors(
    config: PI0ForceConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """pi0's pre/post-processors for ``config``; ``dataset_stats`` must cover the force when given."""
    config.validate_features()
    if dataset_stats is not None:
        check_force_stats(dataset_stats, config.force_key, config.force_normalization, config.force_adapter.force_dim)
    return make_pi0_pre_post_processors(config, dataset_stats)


def check_force_stats(stats: dict[str, dict[str, Any]], key: str, mode: NormalizationMode, dim: int) -> None:
    """Raise unless ``stats[key]`` has the statistics ``mode`` needs, each of ``dim`` values."""
    if key not in stats:
        raise KeyError(f"dataset statistics have no entry for the force key {key!r}; they cover {sorted(stats)}")
    for name in REQUIRED_STATS[mode]:
        if name not in stats[key]:
            raise KeyError(
                f"force normalization {mode.value} needs stats[{key!r}][{name!r}]; it has {sorted(stats[key])}"
            )
        size = torch.as_tensor(stats[key][name]).numel()
        if size != dim:
            raise ValueError(f"stats[{key!r}][{name!r}] must have {dim} values, got {size}")
