"""The force-aware pi05 classes that `wrap_policy` swaps in: the split pass with FVLMoE guidance.

`PI05Host.attach` turns a `PI05Policy` (or a subclass) into ``ForceAware<Policy>`` and its
`PI05Pytorch` into ``ForceAware<Model>`` (`force_adapter_lerobot.force_aware` has the generic part).
pi05-specific: the suffix is exactly the H action tokens, and the time enters the expert as its
norms' adaRMS condition, never as a token; pi05 has no state input in the model (its processor
writes the state into the prompt), so the policy only hands the force to FVLMoE.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from lerobot.policies.common.flow_matching import FlowConvention, make_flow_matching_inputs
from lerobot.policies.pi05.modeling_pi05 import PI05Policy, PI05Pytorch, _prepare_trained_rtc_prefix
from torch import Tensor

from force_adapter_lerobot.force_aware import ForceAwareModel, ForceAwarePolicy
from force_adapter_lerobot.paligemma_split_pass import KeyValue, run_prefix, run_suffix

from .configuration_pi05_force import PI05ForceConfig
from .sized_pi05 import SizedPI05Policy


class ForceAwarePI05Model(ForceAwareModel, PI05Pytorch):
    """pi05's model with the split pass; the force comes from `ForceAwarePI05Policy` per call."""

    def _velocity(
        self,
        x_t: Tensor,
        time: Tensor,
        prefix_pad_masks: Tensor,
        prefix_keys_values: list[KeyValue],
        guidance: Tensor | None,
    ) -> Tensor:
        """The expert's velocity [b, H, A] for the noisy actions ``x_t``, with guidance injected."""
        embs, pad_masks, att_masks, adarms_cond = self.embed_suffix(x_t, time)
        embs, pad_masks, att_masks = self._guided_suffix(embs, pad_masks, att_masks, guidance)
        out = run_suffix(self, embs, pad_masks, att_masks, prefix_pad_masks, prefix_keys_values, adarms_cond)
        out = self._guided_output(out[:, -self.config.chunk_size :], guidance)
        return self._apply_checkpoint(self.action_out_proj, out.to(torch.float32))

    def _prefix_guidance(self, images, img_masks, tokens, masks) -> tuple[Tensor, list[KeyValue], Tensor | None]:
        """The prefix's pad mask, its keys/values, and what the suffix gets from the VLM output and the force."""
        force = self._take_force()
        embs, pad_masks, att_masks = self.embed_prefix(images, img_masks, tokens, masks)
        embs, pad_masks, att_masks = self._fused_prefix(embs, pad_masks, att_masks, force)
        prefix_out, keys_values = run_prefix(self, embs, pad_masks, att_masks)
        return pad_masks, keys_values, self._guidance(prefix_out, pad_masks, force)

    def forward(
        self, images, img_masks, tokens, masks, actions, noise, time, prefix_mask=None, states=None, state_masks=None
    ) -> Tensor:
        """Training loss per element [b, H, A], as `PI05Pytorch.forward`, through the split pass; with
        training-time RTC (``prefix_mask`` [b, H]) the clean prefix actions get the clean time."""
        _refuse_memory_states(states)
        x_t, u_t, model_time = make_flow_matching_inputs(
            actions, noise, time, convention=FlowConvention.NOISE_AT_ONE, prefix_mask=prefix_mask
        )
        pad_masks, keys_values, guidance = self._prefix_guidance(images, img_masks, tokens, masks)
        v_t = self._velocity(x_t, model_time, pad_masks, keys_values, guidance)
        return F.mse_loss(u_t, v_t, reduction="none")

    @torch.no_grad()
    def sample_actions(
        self, images, img_masks, tokens, masks, states=None, state_masks=None, noise=None, num_steps=None, **kwargs
    ) -> Tensor:
        """Denoise an action chunk as `PI05Pytorch.sample_actions`; FVLMoE runs once per chunk. RTC's
        ``trained`` mode clamps the previous chunk's first actions as a clean prefix."""
        _refuse_memory_states(states)
        num_steps = num_steps or self.config.num_inference_steps
        if noise is None:
            shape = (tokens.shape[0], self.config.chunk_size, self.config.max_action_dim)
            noise = self.sample_noise(shape, tokens.device)
        else:
            noise = noise.to(device=tokens.device, dtype=torch.float32)
        pad_masks, keys_values, guidance = self._prefix_guidance(images, img_masks, tokens, masks)
        hard_prefix = hard_prefix_mask = None
        trained_rtc = self._rtc_enabled() and self.rtc_processor.rtc_config.mode == "trained"
        if trained_rtc:
            hard_prefix, hard_prefix_mask = _prepare_trained_rtc_prefix(
                noise,
                kwargs.get("prev_chunk_left_over"),
                int(kwargs.get("inference_delay") or 0),
                int(self.config.rtc_training_max_delay),
            )
        return self._denoise(
            lambda x_t, time: self._velocity(x_t, time, pad_masks, keys_values, guidance),
            noise,
            num_steps,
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
