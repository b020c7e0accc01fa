"""The force-aware pi0 classes that `wrap_policy` swaps in: the split pass with FVLMoE guidance.

`PI0Host.attach` turns a `PI0Policy` (or a subclass) into ``ForceAware<Policy>`` and its
`PI0Pytorch` into ``ForceAware<Model>`` (`force_adapter_lerobot.force_aware` has the generic part).
pi0-specific: the suffix is [state token; H action tokens] with the time mixed into the action
tokens, and ``state_concat`` appends the force to the state before pi0 pads and projects it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from lerobot.policies.common.vla_utils import pad_vector
from lerobot.policies.pi0.modeling_pi0 import PI0Policy, PI0Pytorch
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from force_adapter_lerobot.force_aware import ForceAwareModel, ForceAwarePolicy
from force_adapter_lerobot.paligemma_split_pass import KeyValue, run_prefix, run_suffix

from .configuration_pi0_force import PI0ForceConfig
from .sized_pi0 import SizedPI0Policy


class ForceAwarePI0Model(ForceAwareModel, PI0Pytorch):
    """pi0's model with the split pass; the force comes from `ForceAwarePI0Policy` per call."""

    def _velocity(
        self,
        state: Tensor,
        x_t: Tensor,
        time: Tensor,
        prefix_pad_masks: Tensor,
        prefix_keys_values: list[KeyValue],
        guidance: Tensor | None,
    ) -> Tensor:
        """The expert's velocity [b, H, A] for the noisy actions ``x_t``, with guidance injected."""
        embs, pad_masks, att_masks, _ = self.embed_suffix(state, x_t, time)
        embs, pad_masks, att_masks = self._guided_suffix(embs, pad_masks, att_masks, guidance)
        out = run_suffix(self, embs, pad_masks, att_masks, prefix_pad_masks, prefix_keys_values)
        out = self._guided_output(out[:, -self.config.chunk_size :], guidance)
        return self._apply_checkpoint(self.action_out_proj, out.to(torch.float32))

    def _prefix_guidance(
        self, images, img_masks, lang_tokens, lang_masks
    ) -> tuple[Tensor, list[KeyValue], Tensor | None]:
        """The prefix's pad mask, its keys/values, and what the suffix gets from the VLM output and the force."""
        force = self._take_force()
        embs, pad_masks, att_masks = self.embed_prefix(images, img_masks, lang_tokens, lang_masks)
        embs, pad_masks, att_masks = self._fused_prefix(embs, pad_masks, att_masks, force)
        prefix_out, keys_values = run_prefix(self, embs, pad_masks, att_masks)
        return pad_masks, keys_values, self._guidance(prefix_out, pad_masks, force)

    def forward(self, images, img_masks, lang_tokens, lang_masks, state, actions, noise, time) -> Tensor:
        """Training loss per element [b, H, A], as `PI0Pytorch.forward`, through the split pass."""
        time_expanded = time[:, None, None]
        x_t = time_expanded * noise + (1 - time_expanded) * actions
        u_t = noise - actions
        pad_masks, keys_values, guidance = self._prefix_guidance(images, img_masks, lang_tokens, lang_masks)
        v_t = self._velocity(state, x_t, time, pad_masks, keys_values, guidance)
        return F.mse_loss(u_t, v_t, reduction="none")

    @torch.no_grad()
    def sample_actions(
        self, images, img_masks, lang_tokens, lang_masks, state, noise=None, num_steps=None, **kwargs
    ) -> Tensor:
        """Denoise an action chunk as `PI0Pytorch.sample_actions`; FVLMoE runs once per chunk."""
        num_steps = num_steps or self.config.num_inference_steps
        if noise is None:
            shape = (state.shape[0], self.config.chunk_size, self.config.max_action_dim)
            noise = self.sample_noise(shape, state.device)
        else:
            noise = noise.to(device=state.device, dtype=torch.float32)
        pad_masks, keys_values, guidance = self._prefix_guidance(images, img_masks, lang_tokens, lang_masks)
        return self._denoise(
            lambda x_t, time: self._velocity(state, x_t, time, pad_masks, keys_values, guidance),
            noise,
            num_steps,
            **kwargs,
        )


class ForceAwarePI0Policy(ForceAwarePolicy, PI0Policy):
    """A `PI0Policy` that reads ``batch[force_key]``; made by `wrap_policy`, not constructed directly."""

    config_class_of_wrapped = PI0ForceConfig
    saved_as_registered = (PI0Policy, SizedPI0Policy)

    def prepare_state(self, batch: dict[str, Tensor]) -> Tensor:
        if self.force_adapter_config.fusion != "state_concat":
            return super().prepare_state(batch)
        state = torch.cat([batch[OBS_STATE], self._force(batch).to(batch[OBS_STATE].dtype)], dim=-1)
        return pad_vector(state, self.config.max_state_dim)
