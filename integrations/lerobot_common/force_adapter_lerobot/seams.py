"""Where a fusion's force enters the split pass: one seam for each place a `Fusion` can declare.

The split pass of every host is

    prefix (VLM) -> guidance -> suffix (action expert) -> output (before the action projection),

and a fusion acts at some of these four points: FVLMoE computes its H guidance tokens from the VLM
output and adds them to the suffix's last H tokens (the paper) or to the expert's output (the
released code); a force token joins the prefix's end (``prefix_token``, processed by the VLM) or
opens the suffix (``suffix_token``, a block of its own the action tokens attend to). The model
template (`force_aware_model`) calls the seam its fusion's ``enters`` names; no code here or there
asks for a fusion by name.

Shapes: ``b`` batch, ``p`` prefix tokens, ``s`` suffix tokens, ``d`` VLM width, ``D`` expert width,
``H`` guidance tokens, ``f`` force size.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from torch import Tensor

from force_adapter.fusions import Entry

if TYPE_CHECKING:
    from .force_aware_model import ForceAwareModel

Masked = tuple[Tensor, Tensor, Tensor]  # a sequence [b, s, w] with its pad and attention masks [b, s]


class Seam:
    """What a fusion does at each point of the split pass; this base does nothing at any of them."""

    def prefix(self, model: ForceAwareModel, prefix: Masked, force: Tensor) -> Masked:
        """The prefix [b, p, d] (and its masks) the VLM runs over."""
        return prefix

    def guidance(self, model: ForceAwareModel, prefix_out: Tensor, pad_masks: Tensor, force: Tensor) -> Tensor | None:
        """What the suffix gets from the VLM output [b, p, d] and the force, computed once per chunk."""
        return None

    def suffix(self, model: ForceAwareModel, suffix: Masked, guidance: Tensor | None) -> Masked:
        """The suffix [b, s, D] (and its masks) the action expert runs over."""
        return suffix

    def output(self, model: ForceAwareModel, out: Tensor, guidance: Tensor | None) -> Tensor:
        """The expert's last H outputs [b, H, D], before the action projection."""
        return out


class FVLMoEGuidance(Seam):
    """FVLMoE's H tokens [b, H, D] from [VLM output; force token], added where ``injection`` says."""

    def guidance(self, model: ForceAwareModel, prefix_out: Tensor, pad_masks: Tensor, force: Tensor) -> Tensor:
        if not model.force_adapter_config.vlm_gradient:
            prefix_out = prefix_out.detach()
        return model.run_force_adapter(prefix_out, pad_masks, force).guidance

    def suffix(self, model: ForceAwareModel, suffix: Masked, guidance: Tensor | None) -> Masked:
        if model.force_adapter_config.injection != "suffix_embeddings":
            return suffix
        embs, pad_masks, att_masks = suffix
        horizon = guidance.shape[1]
        tail = embs[:, -horizon:] + guidance.to(embs.dtype)
        return torch.cat([embs[:, :-horizon], tail], dim=1), pad_masks, att_masks

    def output(self, model: ForceAwareModel, out: Tensor, guidance: Tensor | None) -> Tensor:
        if model.force_adapter_config.injection != "expert_output":
            return out
        return out + guidance.to(out.dtype)


class PrefixForceToken(Seam):
    """The force token [b, 1, d] appended to the prefix, in its last token's attention block."""

    def prefix(self, model: ForceAwareModel, prefix: Masked, force: Tensor) -> Masked:
        return with_token(*prefix, model.run_force_adapter(force).token, at_start=False)


class SuffixForceToken(Seam):
    """The force token [b, 1, D] placed first in the suffix, in an attention block of its own."""

    def guidance(self, model: ForceAwareModel, prefix_out: Tensor, pad_masks: Tensor, force: Tensor) -> Tensor:
        return model.run_force_adapter(force).token

    def suffix(self, model: ForceAwareModel, suffix: Masked, guidance: Tensor | None) -> Masked:
        return with_token(*suffix, guidance, at_start=True)


PASS_THROUGH = Seam()  # a fusion whose force does not enter the model, which runs the template for its training options

SEAMS: dict[Entry, Seam] = {  # one for each of `force_adapter.fusions.MODEL_ENTRIES`
    "guidance": FVLMoEGuidance(),
    "prefix_token": PrefixForceToken(),
    "suffix_token": SuffixForceToken(),
}


def with_token(embs: Tensor, pad_masks: Tensor, att_masks: Tensor, token: Tensor, at_start: bool) -> Masked:
    """``token`` [b, 1, w] added to the sequence ``embs`` [b, s, w] and its masks [b, s] (LeRobot's
    convention: an attention mask of 1 starts a block that attends to every earlier block). At the
    start it is a block of its own; at the end it joins the last token's block."""
    token = token.to(embs.dtype)
    valid = pad_masks.new_ones(pad_masks.shape[0], 1)
    if at_start:
        opens = att_masks.new_ones(att_masks.shape[0], 1)
        return (torch.cat([token, embs], 1), torch.cat([valid, pad_masks], 1), torch.cat([opens, att_masks], 1))
    joins = att_masks.new_zeros(att_masks.shape[0], 1)
    return torch.cat([embs, token], 1), torch.cat([pad_masks, valid], 1), torch.cat([att_masks, joins], 1)
