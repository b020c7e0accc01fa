"""The force-aware SmolVLA classes that `wrap_policy` swaps in: its own passes over the VLM cache.

`force_adapter_lerobot` has the template. SmolVLA-specific: the state is the prefix's last token
(so the VLM output FVLMoE reads includes it), the suffix is the H action tokens with the time
mixed in and attends to the VLM's cache, training batches carry the force with a time axis
([b, 1, f], as SmolVLA's ``observation_delta_indices=[0]`` gives every observation), and
``select_action`` computes a chunk without ``predict_action_chunk``.
"""

from __future__ import annotations

import torch
from lerobot.policies.smolvla.modeling_smolvla import SmolVLAPolicy, VLAFlowMatching
from torch import Tensor
from transformers import DynamicCache

from force_adapter_lerobot.force_aware_model import ForceAwareModel, PrefixPass
from force_adapter_lerobot.force_aware_policy import ForceAwarePolicy
from force_adapter_lerobot.seams import Masked

from .configuration_smolvla_force import SmolVLAForceConfig
from .sized_smolvla import SizedSmolVLAPolicy
from .split_pass import run_prefix, run_suffix


class ForceAwareSmolVLAModel(ForceAwareModel, VLAFlowMatching):
    """SmolVLA's model with the split pass; the force comes from `ForceAwareSmolVLAPolicy` per call."""

    def _run_prefix(self, prefix: Masked) -> tuple[Tensor, DynamicCache]:
        return run_prefix(self, *prefix)

    def _run_suffix(self, suffix: Masked, prefix: PrefixPass, conditioning: None) -> Tensor:
        return run_suffix(self, *suffix, prefix.pad_masks, prefix.context)

    def forward(self, images, img_masks, lang_tokens, lang_masks, state, actions, noise=None, time=None) -> Tensor:
        """Training loss per element [b, H, A], as `VLAFlowMatching.forward`, through the split pass."""
        noise = self.sample_noise(actions.shape, actions.device) if noise is None else noise
        time = self.sample_time(actions.shape[0], actions.device) if time is None else time
        return self._flow_matching_loss((images, img_masks, lang_tokens, lang_masks, state), (), actions, noise, time)

    def sample_actions(self, images, img_masks, lang_tokens, lang_masks, state, noise=None, **kwargs) -> Tensor:
        """Denoise an action chunk as `VLAFlowMatching.sample_actions`; FVLMoE runs once per chunk."""
        noise = self._chunk_noise(noise, state)
        prefix = (images, img_masks, lang_tokens, lang_masks, state)
        return self._sample_chunk(prefix, (), noise, self.config.num_steps, **kwargs)


class ForceAwareSmolVLAPolicy(ForceAwarePolicy, SmolVLAPolicy):
    """A `SmolVLAPolicy` that reads ``batch[force_key]``; made by `wrap_policy`, not constructed directly."""

    config_class_of_wrapped = SmolVLAForceConfig
    saved_as_registered = (SmolVLAPolicy, SizedSmolVLAPolicy)

    def _batch_force(self, batch: dict[str, Tensor], key: str, steps: int | None = None) -> Tensor:
        """As every host's, but a training batch's one observation step ([b, 1, f], [b, 1, K, f]) loses
        its time axis."""
        force = batch.get(key)
        if isinstance(force, Tensor) and force.ndim == (3 if steps is None else 4) and force.shape[1] == 1:
            batch = {**batch, key: force[:, 0]}
        return super()._batch_force(batch, key, steps)

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], *, noise: Tensor | None = None, **kwargs) -> Tensor:
        """SmolVLA's own (it calls `_get_action_chunk`, which reads the force)."""
        return SmolVLAPolicy.predict_action_chunk(self, batch, noise=noise, **kwargs)

    def _get_action_chunk(self, batch: dict[str, Tensor], *, noise: Tensor | None = None, **kwargs) -> Tensor:
        """SmolVLA's chunk with the force handed to the model; reached by both `predict_action_chunk`
        and `select_action`. Refused if it is not finite."""
        with self._model_force(batch):
            actions = super()._get_action_chunk(batch, noise=noise, **kwargs)
        self._check_finite(actions, batch)
        return actions
