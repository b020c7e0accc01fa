"""`make_pi0_force_pre_post_processors`: pi0's processors, with the force normalized too.

pi0's pipeline normalizes every input feature by its type's mode; `PI0ForceConfig` types the
force ``ENV`` and maps that type to ``force_normalization``, so the same steps normalize the force
with the dataset's statistics. This factory checks that those statistics are there, and tokenizes
the prompt with ``config.tokenizer`` (PaliGemma's by default, as pi0; a local folder works offline).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs.types import NormalizationMode
from lerobot.policies.pi0.processor_pi0 import Pi0NewLineProcessor
from lerobot.processor import (
    AbsoluteActionsProcessorStep,
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    RelativeActionsProcessorStep,
    TokenizerProcessorStep,
    make_default_policy_processor_steps,
    make_policy_processor_pipelines,
)
from lerobot.utils.constants import OBS_STATE

from .configuration_pi0_force import PI0ForceConfig

logger = logging.getLogger(__name__)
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
    """pi0's pre/post-processors for ``config`` with its tokenizer; ``dataset_stats`` must cover the force."""
    config.validate_features()
    if dataset_stats is not None and config.force_adapter.reads_force:
        check_force_stats(dataset_stats, config.force_key, config.force_normalization, config.force_adapter.force_dim)
    steps = make_default_policy_processor_steps(config, dataset_stats)
    relative = RelativeActionsProcessorStep(
        enabled=config.use_relative_actions,
        exclude_joints=config.relative_exclude_joints,
        action_names=config.action_feature_names,
    )
    # pi0's pipeline (LeRobot's make_pi0_pre_post_processors), with the tokenizer taken from the config.
    tokenizer = TokenizerProcessorStep(
        tokenizer_name=config.tokenizer,
        max_length=config.tokenizer_max_length,
        padding_side="right",
        padding="max_length",
    )
    state = config.robot_state_feature
    force = ForceShapeProcessorStep(
        key=config.force_key, dim=config.force_adapter.force_dim, state_dim=state.shape[0] if state else None
    )
    return make_policy_processor_pipelines(
        input_steps=[steps.rename_observations, steps.add_batch_dim, force, Pi0NewLineProcessor(), tokenizer,
                     steps.to_device, relative, steps.normalize],
        output_steps=[steps.unnormalize, AbsoluteActionsProcessorStep(enabled=config.use_relative_actions,
                      relative_step=relative), steps.to_cpu],
    )  # fmt: skip


@ProcessorStepRegistry.register(name="force_shape_check")
@dataclass
class ForceShapeProcessorStep(ObservationProcessorStep):
    """The force reading as the policy needs it, before the normalizer sees it.

    - An unbatched reading is batched ([dim] -> [1, dim], which LeRobot's batching step leaves alone);
      any other shape than [B, dim] is refused with a message naming the key.
    - Without a force key, a state of exactly ``state_dim + dim`` values is the robot's state with
      the wrench after it: what LeRobot's robot paths (``lerobot-record``, the async policy server)
      make of `lerobot_robot_ft.WithFTSensor`'s observation, which they fold into one state vector.
      The last ``dim`` values become the force. (``state_dim`` None: checkpoints saved before it.)
    """

    key: str = "observation.force"
    dim: int = 6
    state_dim: int | None = None
    _said_split: bool = field(default=False, init=False, repr=False)

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        force = observation.get(self.key)
        state = observation.get(OBS_STATE)
        folded = self.state_dim is not None and isinstance(state, torch.Tensor)
        if force is None and folded and state.shape[-1] == self.state_dim + self.dim:
            if not self._said_split:
                logger.warning(
                    f"no {self.key!r} came and {OBS_STATE!r} has {state.shape[-1]} values, the policy's "
                    f"{self.state_dim} plus {self.dim}: taking its last {self.dim} as the force (how LeRobot's robot "
                    "paths pass lerobot_robot_ft.WithFTSensor's wrench)"
                )
                self._said_split = True
            return {**observation, OBS_STATE: state[..., : self.state_dim], self.key: state[..., self.state_dim :]}
        if not isinstance(force, torch.Tensor):
            return observation  # absent (fusion none) or not yet a tensor: the policy checks it
        if force.shape == (self.dim,):
            return {**observation, self.key: force.unsqueeze(0)}
        if force.ndim != 2 or force.shape[1] != self.dim:
            raise ValueError(f"observation {self.key!r} must have shape [{self.dim}] or [B, {self.dim}], got {list(force.shape)}")
        return observation

    def get_config(self) -> dict[str, Any]:
        return {"key": self.key, "dim": self.dim, "state_dim": self.state_dim}

    def transform_features(self, features):
        return features


def check_force_stats(stats: dict[str, dict[str, Any]], key: str, mode: NormalizationMode, dim: int) -> None:
    """Raise unless ``stats[key]`` has the statistics ``mode`` needs, each of ``dim`` values."""
    if key not in stats:
        raise KeyError(f"dataset statistics have no entry for the force key {key!r}; they cover {sorted(stats)}")
    for name in REQUIRED_STATS[mode]:
        if name not in stats[key]:
            raise KeyError(
                f"force normalization {mode.value} needs stats[{key!r}][{name!r}]; it has {sorted(stats[key])}"
            )
        values = torch.as_tensor(stats[key][name])
        if values.numel() != dim:
            raise ValueError(f"stats[{key!r}][{name!r}] must have {dim} values, got {values.numel()}")
        if not bool(torch.isfinite(values).all()):
            raise ValueError(
                f"dataset statistic stats[{key!r}][{name!r}] is not finite ({values.tolist()}): a recorded force "
                "frame holds NaN or inf; fix or drop it and recompute the dataset's statistics"
            )
