"""`ForceAwareModel`: the flow-matching template every host's force-aware inner model is made of.

A host's `LeRobotHost.attach` swaps the policy's inner model for ``ForceAware<Model>``, this mixin
placed before the model's class, when the model takes the force (attaching the adapter at
``model.force_adapter``) or trains on several flow samples (``flow_samples``). The template runs the
host's passes apart,

    prefix (VLM, once) -> seam: guidance from [VLM output; force] -> suffix (expert) + guidance,

where at inference the prefix and the guidance run once per action chunk and are reused at every
denoising step. The fusion's seam (`seams`) acts between the passes. A host keeps only what its
model does differently: its ``forward`` / ``sample_actions`` signatures, and the hooks below where
its passes differ (pi0's state token and pi05's adaRMS time are in their suffix embeddings,
SmolVLA's cache in its passes).

The force reaches the model through its `ForceChannel`, set by the policy for one call: LeRobot's
``policy.forward`` calls ``model.forward(images, ..., actions)`` with no room for another input, and
keeping that call is what lets the wrapped policy stay an instance of its class.

Shapes: ``b`` batch, ``p`` prefix tokens, ``s`` suffix tokens, ``H`` chunk, ``A`` action size.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, NamedTuple

import torch
import torch.nn.functional as F
from lerobot.policies.common.flow_matching import FlowConvention, euler_integrate, make_flow_matching_inputs
from torch import Tensor

from force_adapter import ForceAdapterConfig, ForceTokenOutput, FVLMoEOutput

from .seams import PASS_THROUGH, SEAMS, Masked, Seam

ADAPTER_ATTR = "force_adapter"  # state-dict prefix: "model.force_adapter."


@dataclass
class ForceChannel:
    """The force's way into the model: this call's reading, set by the policy, and what the adapter made of it."""

    reading: Tensor | None = None  # [b, f] (or [b, K, f] with a force history), while a policy call runs
    adapter_output: FVLMoEOutput | ForceTokenOutput | None = None  # the adapter's last output (router, losses)
    step_window: Tensor | None = None  # with a force history: this control step's readings, while select_action runs


class PrefixPass(NamedTuple):
    """What the suffix needs of one prefix pass."""

    pad_masks: Tensor  # [b, p]
    context: Any  # the VLM's keys/values per layer, or a cache: what the suffix attends to
    guidance: Tensor | None  # the seam's guidance for the suffix (FVLMoE's [b, H, D], a force token [b, 1, D])


class ForceAwareModel:
    """Mixin for a policy's inner model: the split flow-matching pass with the fusion's seam."""

    force_adapter_config: ForceAdapterConfig
    force_channel: ForceChannel

    @contextlib.contextmanager
    def force_input(self, force: Tensor) -> Iterator[None]:
        """Make ``force`` [b, f] the force reading for the calls inside the block."""
        self.force_channel.reading = force
        try:
            yield
        finally:
            self.force_channel.reading = None

    def run_force_adapter(self, *inputs: Tensor) -> FVLMoEOutput | ForceTokenOutput:
        """The adapter on ``inputs``; its output is kept in the channel (the router's losses and routing)."""
        out = getattr(self, ADAPTER_ATTR)(*inputs)
        self.force_channel.adapter_output = out
        return out

    @property
    def seam(self) -> Seam:
        return SEAMS.get(self.force_adapter_config.fusion_spec.enters, PASS_THROUGH)

    # A host's hooks, where its model differs; the defaults fit LeRobot's pi0, pi05 and SmolVLA.

    def _prefix_embeddings(self, prefix: tuple) -> Masked:
        """The prefix [b, p, d] and its masks from the host's prefix inputs (images, masks, tokens, ...)."""
        return self.embed_prefix(*prefix)

    def _suffix_embeddings(self, x_t: Tensor, time: Tensor, suffix: tuple) -> tuple[Masked, Tensor | None]:
        """The suffix [b, s, D] and its masks for the noisy actions, and the expert's norm conditioning
        (pi05's adaRMS time; None elsewhere). ``suffix``: the host's inputs before ``x_t`` (pi0's state)."""
        embs, pad_masks, att_masks, *conditioning = self.embed_suffix(*suffix, x_t, time)
        return (embs, pad_masks, att_masks), (conditioning[0] if conditioning else None)

    def _run_prefix(self, prefix: Masked) -> tuple[Tensor, Any]:
        """The VLM's output [b, p, d] over the prefix and the context the suffix attends to."""
        raise NotImplementedError

    def _run_suffix(self, suffix: Masked, prefix: PrefixPass, conditioning: Tensor | None) -> Tensor:
        """The expert's output [b, s, D] over the suffix, attending to the prefix's context."""
        raise NotImplementedError

    def _action_head(self, out: Tensor) -> Tensor:
        """The velocity [b, H, A] from the expert's last H outputs (float32)."""
        return self.action_out_proj(out)

    # The template.

    def _prefix_pass(self, prefix: tuple) -> PrefixPass:
        """The VLM over the (fused) prefix, and the guidance the suffix gets from its output and the force."""
        force = self._force_reading()
        embs = self.seam.prefix(self, self._prefix_embeddings(prefix), force)
        prefix_out, context = self._run_prefix(embs)
        return PrefixPass(embs[1], context, self.seam.guidance(self, prefix_out, embs[1], force))

    def _velocity(self, x_t: Tensor, time: Tensor, prefix: PrefixPass, suffix: tuple) -> Tensor:
        """The expert's velocity [b, H, A] for the noisy actions ``x_t`` [b, H, A], guided."""
        embs, conditioning = self._suffix_embeddings(x_t, time, suffix)
        embs = self.seam.suffix(self, embs, prefix.guidance)
        out = self._run_suffix(embs, prefix, conditioning)
        out = self.seam.output(self, out[:, -self.config.chunk_size :], prefix.guidance)
        return self._action_head(out.to(torch.float32))

    def _flow_matching_loss(
        self,
        prefix: tuple,
        suffix: tuple,
        actions: Tensor,
        noise: Tensor,
        time: Tensor,
        prefix_mask: Tensor | None = None,
    ) -> Tensor:
        """The training loss per element [b, H, A], as the base's ``forward``; with training-time RTC
        (``prefix_mask`` [b, H]) the clean prefix actions get the clean time. With ``flow_samples`` = n
        the prefix runs once and the expert for ``noise``/``time`` and n - 1 more draws; the loss is the
        mean of the n."""
        prefix_pass = self._prefix_pass(prefix)
        losses = []
        for sample in range(self.force_adapter_config.flow_samples):
            if sample:
                noise = self.sample_noise(actions.shape, actions.device)
                time = self.sample_time(actions.shape[0], actions.device)
            x_t, u_t, model_time = make_flow_matching_inputs(
                actions, noise, time, convention=FlowConvention.NOISE_AT_ONE, prefix_mask=prefix_mask
            )
            losses.append(F.mse_loss(u_t, self._velocity(x_t, model_time, prefix_pass, suffix), reduction="none"))
        return losses[0] if len(losses) == 1 else torch.stack(losses).mean(dim=0)

    def _chunk_noise(self, noise: Tensor | None, like: Tensor) -> Tensor:
        """The initial noise [b, H, A] of a chunk: ``noise`` on ``like``'s device, or a fresh draw."""
        if noise is None:
            return self.sample_noise((like.shape[0], self.config.chunk_size, self.config.max_action_dim), like.device)
        return noise.to(device=like.device, dtype=torch.float32)

    def _sample_chunk(self, prefix: tuple, suffix: tuple, noise: Tensor, num_steps: int, **kwargs) -> Tensor:
        """An action chunk [b, H, A] denoised from ``noise`` as the base's ``sample_actions``; the prefix
        and the guidance run once (``kwargs``: `_denoise`'s)."""
        prefix_pass = self._prefix_pass(prefix)
        return self._denoise(
            lambda x_t, time: self._velocity(x_t, time, prefix_pass, suffix), noise, num_steps, **kwargs
        )

    def _denoise(
        self,
        velocity: Callable[[Tensor, Tensor], Tensor],
        noise: Tensor,
        num_steps: int,
        guided_rtc: bool = True,
        hard_prefix: Tensor | None = None,
        hard_prefix_mask: Tensor | None = None,
        **kwargs,
    ) -> Tensor:
        """The base's Euler integration of ``velocity(x_t, t)`` from ``noise`` [b, H, A], with RTC's
        guidance when enabled and ``guided_rtc`` (``kwargs``: RTC's ``inference_delay``,
        ``prev_chunk_left_over``, ``execution_horizon``), or a clean ``hard_prefix`` [b, H, A] clamped
        where ``hard_prefix_mask`` is set (RTC's trained mode)."""
        return euler_integrate(
            velocity,
            noise,
            num_steps,
            rtc_processor=self.rtc_processor,
            rtc_enabled=self._rtc_enabled() and guided_rtc,
            inference_delay=kwargs.get("inference_delay"),
            prev_chunk_left_over=kwargs.get("prev_chunk_left_over"),
            execution_horizon=kwargs.get("execution_horizon"),
            hard_prefix=hard_prefix,
            hard_prefix_mask=hard_prefix_mask,
        )

    def _force_reading(self) -> Tensor | None:
        """This call's force; None for a fusion whose force does not enter the model."""
        if not self.force_adapter_config.fusion_spec.model_reads_force:
            return None
        if self.force_channel.reading is None:
            raise RuntimeError(
                f"the force-aware model {type(self).__name__} was called without a force reading; call the policy "
                f"(forward / predict_action_chunk / select_action), which reads batch[{self.force_adapter_config.force_key!r}]"
            )
        return self.force_channel.reading
