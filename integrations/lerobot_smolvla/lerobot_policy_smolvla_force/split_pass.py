"""SmolVLA's prefix and suffix passes run apart, through its own key/value cache.

SmolVLA's training pass runs VLM and expert jointly, so the VLM output never exists before the
suffix is embedded. Its inference path already splits them: a prefill over the prefix fills a
cache (every layer's keys/values, post-RoPE) and returns the VLM output (the final norm after the
last kept layer, the state token included), then the suffix runs against the cache (self-attention
layers attend to the cached prefix; cross-attention layers read the VLM's keys/values of the same
layer). The same two calls with gradients are the split pass: equal to the joint pass, gradients
included (SmolVLA has no gradient checkpointing, so holding the cache costs nothing extra).

Shapes: ``b`` batch, ``p`` prefix tokens, ``s`` suffix tokens, ``d`` VLM width, ``D`` expert width.
"""

from __future__ import annotations

import torch
from lerobot.policies.common.vla_utils import make_att_2d_masks
from lerobot.policies.smolvla.modeling_smolvla import VLAFlowMatching
from torch import Tensor
from transformers import DynamicCache


def run_prefix(
    model: VLAFlowMatching, embs: Tensor, pad_masks: Tensor, att_masks: Tensor
) -> tuple[Tensor, DynamicCache]:
    """The VLM over the prefix ``embs`` [b, p, d]: its output [b, p, d] and the filled cache."""
    (output, _), cache = model.vlm_with_expert.forward(
        attention_mask=make_att_2d_masks(pad_masks, att_masks),
        position_ids=torch.cumsum(pad_masks, dim=1) - 1,
        past_key_values=None,
        inputs_embeds=[embs, None],
        use_cache=True,
    )
    return output, cache


def run_suffix(
    model: VLAFlowMatching,
    embs: Tensor,
    pad_masks: Tensor,
    att_masks: Tensor,
    prefix_pad_masks: Tensor,
    cache: DynamicCache,
) -> Tensor:
    """The expert over the suffix ``embs`` [b, s, D] against the prefix's cache, left as it was filled."""
    batch, suffix_len = pad_masks.shape
    prefix_len = prefix_pad_masks.shape[1]
    prefix_mask = prefix_pad_masks[:, None, :].expand(batch, suffix_len, prefix_len)
    (_, output), _ = model.vlm_with_expert.forward(
        attention_mask=torch.cat([prefix_mask, make_att_2d_masks(pad_masks, att_masks)], dim=2),
        position_ids=prefix_pad_masks.sum(dim=-1, keepdim=True) + torch.cumsum(pad_masks, dim=1) - 1,
        past_key_values=cache,
        inputs_embeds=[None, embs],
        use_cache=True,
    )
    for layer in cache.layers:  # self-attention layers appended the suffix's keys/values
        layer.crop(prefix_len - layer.get_seq_length())
    return output
