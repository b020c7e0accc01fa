"""The force-aware pi0 classes that `wrap_policy` swaps in (`force_adapter_lerobot` has the template).

pi0-specific: the suffix is [state token; H action tokens] with the time mixed into the action
tokens, so the state is the suffix's input; ``state_concat`` appends the force to the state before
pi0 pads and projects it (`ForceAwarePolicy.prepare_state`).
"""

from __future__ import annotations

import torch
from lerobot.policies.pi0.modeling_pi0 import PI0Policy, PI0Pytorch
from torch import Tensor

from force_adapter_lerobot.force_aware_model import ForceAwareModel
from force_adapter_lerobot.force_aware_policy import ForceAwarePolicy
from force_adapter_lerobot.paligemma.split_pass import PaliGemmaSplitPass

from .configuration_pi0_force import PI0ForceConfig
from .sized_pi0 import SizedPI0Policy


class ForceAwarePI0Model(PaliGemmaSplitPass, ForceAwareModel, PI0Pytorch):
    """pi0's model with the split pass; the force comes from `ForceAwarePI0Policy` per call."""

    def forward(self, images, img_masks, lang_tokens, lang_masks, state, actions, noise, time) -> Tensor:
        """Training loss per element [b, H, A], as `PI0Pytorch.forward`, through the split pass."""
        return self._flow_matching_loss((images, img_masks, lang_tokens, lang_masks), (state,), actions, noise, time)

    @torch.no_grad()
    def sample_actions(
        self, images, img_masks, lang_tokens, lang_masks, state, noise=None, num_steps=None, **kwargs
    ) -> Tensor:
        """Denoise an action chunk as `PI0Pytorch.sample_actions`; FVLMoE runs once per chunk."""
        noise = self._chunk_noise(noise, state)
        steps = num_steps or self.config.num_inference_steps
        return self._sample_chunk((images, img_masks, lang_tokens, lang_masks), (state,), noise, steps, **kwargs)


class ForceAwarePI0Policy(ForceAwarePolicy, PI0Policy):
    """A `PI0Policy` that reads ``batch[force_key]``; made by `wrap_policy`, not constructed directly."""

    config_class_of_wrapped = PI0ForceConfig
    saved_as_registered = (PI0Policy, SizedPI0Policy)
