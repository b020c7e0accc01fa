"""pi0's and pi05's prefix and suffix passes run apart, layer by layer, with the prefix keys/values explicit.

Both run LeRobot's PaliGemma-with-expert backbone (`lerobot.policies.pi_gemma` layers, the same
module paths); pi05's expert also takes the time as adaRMS conditioning (``adarms_cond``). Their
training pass runs VLM and action expert jointly, so the VLM's final output does not
exist when the suffix is embedded. Running the prefix first and the suffix against its
keys/values gives the same suffix output (the prefix never attends to the suffix) at the same
cost, and exposes the VLM output to the force adapter.

The keys/values are returned per layer rather than kept in a transformers cache: with gradient
checkpointing the cache is switched off, while explicit per-layer outputs checkpoint like any
tensor, so the split pass keeps gradient checkpointing's memory saving and gradients still reach
the VLM through the suffix's attention to them.

Shapes: ``b`` batch, ``p`` prefix tokens, ``s`` suffix tokens, ``h`` KV heads, ``c`` head width.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.utils.checkpoint
from lerobot.policies.common.vla_utils import make_att_2d_masks, prepare_attention_masks_4d
from torch import Tensor, nn

from ..force_aware_model import PrefixPass
from ..seams import Masked

KeyValue = tuple[Tensor, Tensor]  # ([b, h, p, c], [b, h, p, c]) after rotary embedding
PaliGemmaModel = nn.Module  # PI0Pytorch or PI05Pytorch: ``paligemma_with_expert``, ``gradient_checkpointing_enabled``


class _KeyValueTap:
    """The part of a transformers cache that `GemmaAttention` uses: ``update(k, v, layer_idx)``.

    With ``prefix`` it prepends the prefix keys/values; without, it records this layer's own.
    """

    def __init__(self, prefix: KeyValue | None = None) -> None:
        self.prefix = prefix
        self.recorded: KeyValue | None = None

    def update(self, key: Tensor, value: Tensor, *args, **kwargs) -> KeyValue:
        if self.prefix is None:
            self.recorded = (key, value)
            return key, value
        return torch.cat([self.prefix[0], key], dim=2), torch.cat([self.prefix[1], value], dim=2)


def _prefix_layer(layer: nn.Module, hidden: Tensor, mask: Tensor, cos: Tensor, sin: Tensor) -> tuple[Tensor, ...]:
    tap = _KeyValueTap()
    hidden = layer(hidden, attention_mask=mask, position_embeddings=(cos, sin), past_key_values=tap)
    return hidden, *tap.recorded


def _suffix_layer(
    layer: nn.Module,
    hidden: Tensor,
    mask: Tensor,
    cos: Tensor,
    sin: Tensor,
    key: Tensor,
    value: Tensor,
    adarms_cond: Tensor | None,
) -> Tensor:
    tap = _KeyValueTap(prefix=(key, value))
    return layer(
        hidden, attention_mask=mask, position_embeddings=(cos, sin), past_key_values=tap, adarms_cond=adarms_cond
    )


def _runner(model: PaliGemmaModel) -> Callable:
    """Calls a layer function under gradient checkpointing when the model has it on, as its joint pass does."""
    if model.gradient_checkpointing_enabled and model.training:
        return lambda fn, *args: torch.utils.checkpoint.checkpoint(
            fn, *args, use_reentrant=False, preserve_rng_state=False
        )
    return lambda fn, *args: fn(*args)


def use_eager_attention(model: PaliGemmaModel) -> None:
    """Use the eager attention that the model's own joint and cached passes use."""
    pwe = model.paligemma_with_expert
    pwe.paligemma.model.language_model.config._attn_implementation = "eager"
    pwe.gemma_expert.model.config._attn_implementation = "eager"


def run_prefix(
    model: PaliGemmaModel, embs: Tensor, pad_masks: Tensor, att_masks: Tensor
) -> tuple[Tensor, list[KeyValue]]:
    """VLM over the prefix ``embs`` [b, p, d]: its final-norm output [b, p, d] and per-layer keys/values."""
    language_model = model.paligemma_with_expert.paligemma.model.language_model
    mask = prepare_attention_masks_4d(make_att_2d_masks(pad_masks, att_masks))
    positions = torch.cumsum(pad_masks, dim=1) - 1
    hidden = embs.to(language_model.layers[0].self_attn.q_proj.weight.dtype)
    cos, sin = language_model.rotary_emb(hidden, positions)
    run = _runner(model)
    keys_values = []
    for layer in language_model.layers:
        hidden, key, value = run(_prefix_layer, layer, hidden, mask, cos, sin)
        keys_values.append((key, value))
    output, _ = language_model.norm(hidden)
    return output, keys_values


def run_suffix(
    model: PaliGemmaModel,
    embs: Tensor,
    pad_masks: Tensor,
    att_masks: Tensor,
    prefix_pad_masks: Tensor,
    prefix_keys_values: list[KeyValue],
    adarms_cond: Tensor | None = None,
) -> Tensor:
    """Action expert over the suffix ``embs`` [b, s, D], attending to the prefix keys/values;
    ``adarms_cond`` [b, D] conditions its norms (pi05's time), None for plain norms (pi0)."""
    expert = model.paligemma_with_expert.gemma_expert.model
    batch, suffix_len = pad_masks.shape
    prefix_mask = prefix_pad_masks[:, None, :].expand(batch, suffix_len, prefix_pad_masks.shape[1])
    mask = prepare_attention_masks_4d(torch.cat([prefix_mask, make_att_2d_masks(pad_masks, att_masks)], dim=2))
    positions = prefix_pad_masks.sum(dim=-1, keepdim=True) + torch.cumsum(pad_masks, dim=1) - 1
    hidden = embs.to(expert.layers[0].self_attn.q_proj.weight.dtype)
    # The joint pass applies the VLM's rotary embedding to both streams; do the same.
    cos, sin = model.paligemma_with_expert.paligemma.model.language_model.rotary_emb(hidden, positions)
    run = _runner(model)
    for layer, (key, value) in zip(expert.layers, prefix_keys_values, strict=True):
        hidden = run(_suffix_layer, layer, hidden, mask, cos, sin, key, value, adarms_cond)
    output, _ = expert.norm(hidden, adarms_cond)
    return output


class PaliGemmaSplitPass:
    """The `ForceAwareModel` hooks of a model on the PaliGemma backbone: its passes run apart, as above."""

    def _run_prefix(self, prefix: Masked) -> tuple[Tensor, list[KeyValue]]:
        return run_prefix(self, *prefix)

    def _run_suffix(self, suffix: Masked, prefix: PrefixPass, conditioning: Tensor | None) -> Tensor:
        return run_suffix(self, *suffix, prefix.pad_masks, prefix.context, conditioning)

    def _action_head(self, out: Tensor) -> Tensor:
        return self._apply_checkpoint(self.action_out_proj, out)
