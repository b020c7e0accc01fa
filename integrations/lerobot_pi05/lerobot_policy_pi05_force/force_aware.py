"""The force-aware pi05 classes that `wrap_policy` swaps in (`force_adapter_lerobot` has the template).

pi05-specific: the suffix is exactly the H action tokens, and the time enters the expert as its
norms' adaRMS condition, never as a token; pi05 has no state input in the model (its processor
writes the state, and with ``state_concat`` the force, into the prompt). Training-time RTC keeps a
clean prefix of actions, and its inference mode clamps the previous chunk's first actions.
"""

from __future__ import annotations

import torch
from lerobot.policies.pi05.modeling_pi05 import PI05Policy, PI05Pytorch, _prepare_trained_rtc_prefix
from torch import Tensor

from force_adapter_lerobot.force_aware_model import ForceAwareModel
from force_adapter_lerobot.force_aware_policy import ForceAwarePolicy
from force_adapter_lerobot.paligemma.split_pass import PaliGemmaSplitPass

from .configuration_pi05_force import PI05ForceConfig
from .sized_pi05 import SizedPI05Policy


class ForceAwarePI05Model(PaliGemmaSplitPass, ForceAwareModel, PI05Pytorch):
    """pi05's model with the split pass; the force comes from `ForceAwarePI05Policy` per call."""

    def forward(
        self, images, img_masks, tokens, masks, actions, noise, time, prefix_mask=None, states=None, state_masks=None
    ) -> Tensor:
        """Training loss per element [b, H, A], as `PI05Pytorch.forward`, through the split pass; with
        training-time RTC (``prefix_mask`` [b, H]) the clean prefix actions get the clean time."""
        _refuse_memory_states(states)
        return self._flow_matching_loss((images, img_masks, tokens, masks), (), actions, noise, time, prefix_mask)

    @torch.no_grad()
    def sample_actions(
        self, images, img_masks, tokens, masks, states=None, state_masks=None, noise=None, num_steps=None, **kwargs
    ) -> Tensor:
        """Denoise an action chunk as `PI05Pytorch.sample_actions`; FVLMoE runs once per chunk. RTC's
        ``trained`` mode clamps the previous chunk's first actions as a clean prefix."""
        _refuse_memory_states(states)
        noise = self._chunk_noise(noise, tokens)
        hard_prefix = hard_prefix_mask = None
        trained_rtc = self._rtc_enabled() and self.rtc_processor.rtc_config.mode == "trained"
        if trained_rtc:
            hard_prefix, hard_prefix_mask = _prepare_trained_rtc_prefix(
                noise,
                kwargs.get("prev_chunk_left_over"),
                int(kwargs.get("inference_delay") or 0),
                int(self.config.rtc_training_max_delay),
            )
        return self._sample_chunk(
            (images, img_masks, tokens, masks),
            (),
            noise,
            num_steps or self.config.num_inference_steps,
            guided_rtc=not trained_rtc,
            hard_prefix=hard_prefix,
            hard_prefix_mask=hard_prefix_mask,
            **kwargs,
        )


def _refuse_memory_states(states: Tensor | None) -> None:
    if states is not None:
        raise ValueError(
            "pi05_force does not support pi05's proprioceptive memory (use_proprioceptive_memory): "
            "the split pass embeds the prefix without the state history"
        )


class ForceAwarePI05Policy(ForceAwarePolicy, PI05Policy):
    """A `PI05Policy` that reads ``batch[force_key]``; made by `wrap_policy`, not constructed directly."""

    config_class_of_wrapped = PI05ForceConfig
    saved_as_registered = (PI05Policy, SizedPI05Policy)
