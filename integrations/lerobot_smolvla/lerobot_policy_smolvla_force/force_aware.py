"""The force-aware SmolVLA classes that `wrap_policy` swaps in: the split pass with FVLMoE guidance.

`SmolVLAHost.attach` turns a `SmolVLAPolicy` (or a subclass) into ``ForceAware<Policy>`` and its
`VLAFlowMatching` into ``ForceAware<Model>`` (`force_adapter_lerobot.force_aware` has the generic
part). SmolVLA-specific: the state is the prefix's last token (so the VLM output FVLMoE reads
includes it), the suffix is the H action tokens with the time mixed in, training batches carry
the force with a time axis ([b, 1, f], as SmolVLA's ``observation_delta_indices=[0]`` gives every
observation), and ``select_action`` computes a chunk without ``predict_action_chunk``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from lerobot.policies.common.vla_utils import pad_vector
from lerobot.policies.smolvla.modeling_smolvla import SmolVLAPolicy, VLAFlowMatching
from lerobot.utils.constants import OBS_STATE
from torch import Tensor
from transformers import DynamicCache

from force_adapter_lerobot.force_aware import ForceAwareModel, ForceAwarePolicy

from .configuration_smolvla_force import SmolVLAForceConfig
from .sized_smolvla import SizedSmolVLAPolicy
from .split_pass import run_prefix, run_suffix


class ForceAwareSmolVLAModel(ForceAwareModel, VLAFlowMatching):
    """SmolVLA's model with the split pass; the force comes from `ForceAwareSmolVLAPolicy` per call."""

    def _velocity(
        self, x_t: Tensor, time: Tensor, prefix_pad_masks: Tensor, cache: DynamicCache, guidance: Tensor | None
    ) -> Tensor:
        """The expert's velocity [b, H, A] for the noisy actions ``x_t``, with guidance injected."""
        embs, pad_masks, att_masks = self.embed_suffix(x_t, time)
        embs, pad_masks, att_masks = self._guided_suffix(embs, pad_masks, att_masks, guidance)
        out = run_suffix(self, embs, pad_masks, att_masks, prefix_pad_masks, cache)
        out = self._guided_output(out[:, -self.config.chunk_size :], guidance)
        return self.action_out_proj(out.to(torch.float32))

    def _prefix_guidance(
        self, images, img_masks, lang_tokens, lang_masks, state
    ) -> tuple[Tensor, DynamicCache, Tensor | None]:
        """The prefix's pad mask, its cache, and what the suffix gets from the VLM output and the force."""
        force = self._take_force()
        embs, pad_masks, att_masks = self.embed_prefix(images, img_masks, lang_tokens, lang_masks, state=state)
        embs, pad_masks, att_masks = self._fused_prefix(embs, pad_masks, att_masks, force)
        prefix_out, cache = run_prefix(self, embs, pad_masks, att_masks)
        return pad_masks, cache, self._guidance(prefix_out, pad_masks, force)

    def forward(self, images, img_masks, lang_tokens, lang_masks, state, actions, noise=None, time=None) -> Tensor:
        """Training loss per element [b, H, A], as `VLAFlowMatching.forward`, through the split pass."""
        noise = self.sample_noise(actions.shape, actions.device) if noise is None else noise
        time = self.sample_time(actions.shape[0], actions.device) if time is None else time
        time_expanded = time[:, None, None]
        x_t = time_expanded * noise + (1 - time_expanded) * actions
        u_t = noise - actions
        pad_masks, cache, guidance = self._prefix_guidance(images, img_masks, lang_tokens, lang_masks, state)
        v_t = self._velocity(x_t, time, pad_masks, cache, guidance)
        return F.mse_loss(u_t, v_t, reduction="none")

    def sample_actions(self, images, img_masks, lang_tokens, lang_masks, state, noise=None, **kwargs) -> Tensor:
        """Denoise an action chunk as `VLAFlowMatching.sample_actions`; FVLMoE runs once per chunk."""
        if noise is None:
            noise = self.sample_noise(
                (state.shape[0], self.config.chunk_size, self.config.max_action_dim), state.device
            )
        else:
            noise = noise.to(device=state.device, dtype=torch.float32)
        pad_masks, cache, guidance = self._prefix_guidance(images, img_masks, lang_tokens, lang_masks, state)
        return self._denoise(
            lambda x_t, time: self._velocity(x_t, time, pad_masks, cache, guidance),
            noise,
            self.config.num_steps,
            **kwargs,
        )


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

    def prepare_state(self, batch: dict[str, Tensor]) -> Tensor:
        if self.force_adapter_config.fusion != "state_concat":
            return super().prepare_state(batch)
        state = batch[OBS_STATE][:, -1, :] if batch[OBS_STATE].ndim > 2 else batch[OBS_STATE]
        state = torch.cat([state, self._force(batch).to(state.dtype)], dim=-1)
        return pad_vector(state, self.config.max_state_dim)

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
