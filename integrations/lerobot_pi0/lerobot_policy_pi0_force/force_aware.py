"""The force-aware pi0 classes that `wrap_policy` swaps in: the split pass with FVLMoE guidance.

`PI0Host.attach` turns a `PI0Policy` (or a subclass) into ``ForceAware<Policy>`` and its
`PI0Pytorch` into ``ForceAware<Model>``, both subclasses made once per base class, so the wrapped
policy is still an instance of its class and keeps its API. The policy reads and validates the
force from the batch and hands it to the model for one call; the model runs

    prefix (VLM, once) -> FVLMoE(VLM output, force) -> suffix (expert) + guidance,

where at inference the prefix and FVLMoE run once per action chunk and the guidance is reused
at every denoising step.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import torch
import torch.nn.functional as F
from huggingface_hub.constants import SAFETENSORS_SINGLE_FILE
from lerobot.configs import PreTrainedConfig
from lerobot.policies.common.flow_matching import euler_integrate
from lerobot.policies.common.vla_utils import pad_vector
from lerobot.policies.factory import get_policy_class
from lerobot.policies.pi0.modeling_pi0 import PI0Policy, PI0Pytorch
from lerobot.utils.constants import OBS_STATE
from safetensors.torch import load_file
from torch import Tensor

from force_adapter import ForceAdapterConfig, FVLMoEOutput, wrap_policy
from force_adapter.force_input import get_force

from .configuration_pi0_force import PI0ForceConfig
from .pretrained_weights import FORCE_CONFIG_FILE, checkpoint_file, hub_kwargs, load_strict
from .sized_pi0 import SizedPI0Policy
from .split_pass import KeyValue, run_prefix, run_suffix

ADAPTER_ATTR = "force_adapter"  # state-dict prefix: "model.force_adapter."
CONFIG_FILE = FORCE_CONFIG_FILE


class ForceAwarePI0Model(PI0Pytorch):
    """pi0's model with the split pass; the force comes from `ForceAwarePI0Policy` per call."""

    force_adapter_config: ForceAdapterConfig
    _force: Tensor | None = None
    last_adapter_output: FVLMoEOutput | None = None

    @contextlib.contextmanager
    def force_input(self, force: Tensor) -> Iterator[None]:
        """Make ``force`` [b, f] the force reading for the calls inside the block."""
        self._force = force
        try:
            yield
        finally:
            self._force = None

    def _take_force(self) -> Tensor:
        if self._force is None:
            raise RuntimeError(
                "the force-aware pi0 model was called without a force reading; call the policy "
                f"(forward / predict_action_chunk / select_action), which reads batch[{self.force_adapter_config.force_key!r}]"
            )
        return self._force

    def _guidance(self, prefix_out: Tensor, prefix_pad_masks: Tensor, force: Tensor) -> Tensor:
        if not self.force_adapter_config.vlm_gradient:
            prefix_out = prefix_out.detach()
        out = self.force_adapter(prefix_out, prefix_pad_masks, force)
        self.last_adapter_output = out
        return out.guidance

    def _velocity(
        self,
        state: Tensor,
        x_t: Tensor,
        time: Tensor,
        prefix_pad_masks: Tensor,
        prefix_keys_values: list[KeyValue],
        guidance: Tensor,
    ) -> Tensor:
        """The expert's velocity [b, H, A] for the noisy actions ``x_t``, with guidance injected."""
        embs, pad_masks, att_masks, _ = self.embed_suffix(state, x_t, time)
        horizon = guidance.shape[1]
        if self.force_adapter_config.injection == "suffix_embeddings":
            tail = embs[:, -horizon:] + guidance.to(embs.dtype)
            embs = torch.cat([embs[:, :-horizon], tail], dim=1)
        out = run_suffix(self, embs, pad_masks, att_masks, prefix_pad_masks, prefix_keys_values)
        out = out[:, -self.config.chunk_size :]
        if self.force_adapter_config.injection == "expert_output":
            out = out + guidance.to(out.dtype)
        return self._apply_checkpoint(self.action_out_proj, out.to(torch.float32))

    def forward(self, images, img_masks, lang_tokens, lang_masks, state, actions, noise, time) -> Tensor:
        """Training loss per element [b, H, A], as `PI0Pytorch.forward`, through the split pass."""
        force = self._take_force()
        time_expanded = time[:, None, None]
        x_t = time_expanded * noise + (1 - time_expanded) * actions
        u_t = noise - actions
        embs, pad_masks, att_masks = self.embed_prefix(images, img_masks, lang_tokens, lang_masks)
        prefix_out, keys_values = run_prefix(self, embs, pad_masks, att_masks)
        guidance = self._guidance(prefix_out, pad_masks, force)
        v_t = self._velocity(state, x_t, time, pad_masks, keys_values, guidance)
        return F.mse_loss(u_t, v_t, reduction="none")

    @torch.no_grad()
    def sample_actions(
        self, images, img_masks, lang_tokens, lang_masks, state, noise=None, num_steps=None, **kwargs
    ) -> Tensor:
        """Denoise an action chunk as `PI0Pytorch.sample_actions`; FVLMoE runs once per chunk."""
        force = self._take_force()
        num_steps = num_steps or self.config.num_inference_steps
        if noise is None:
            shape = (state.shape[0], self.config.chunk_size, self.config.max_action_dim)
            noise = self.sample_noise(shape, state.device)
        embs, pad_masks, att_masks = self.embed_prefix(images, img_masks, lang_tokens, lang_masks)
        prefix_out, keys_values = run_prefix(self, embs, pad_masks, att_masks)
        guidance = self._guidance(prefix_out, pad_masks, force)
        return euler_integrate(
            lambda x_t, time: self._velocity(state, x_t, time, pad_masks, keys_values, guidance),
            noise,
            num_steps,
            rtc_processor=self.rtc_processor,
            rtc_enabled=self._rtc_enabled(),
            inference_delay=kwargs.get("inference_delay"),
            prev_chunk_left_over=kwargs.get("prev_chunk_left_over"),
            execution_horizon=kwargs.get("execution_horizon"),
        )


class ForceAwarePI0Policy(PI0Policy):
    """A `PI0Policy` that reads ``batch[force_key]``; made by `wrap_policy`, not constructed directly."""

    force_adapter_config: ForceAdapterConfig
    force_base_class: type[PI0Policy]  # the class that was wrapped

    def __init__(self, *args, **kwargs) -> None:
        raise TypeError(
            "force-aware policies are made by force_adapter.wrap_policy(policy, config) "
            "or loaded with from_pretrained, not constructed directly"
        )

    def _force(self, batch: dict[str, Tensor]) -> Tensor:
        cfg = self.force_adapter_config
        device = next(self.parameters()).device
        return get_force(batch, cfg.force_key, cfg.force_dim, batch[OBS_STATE].shape[0], device)

    def prepare_state(self, batch: dict[str, Tensor]) -> Tensor:
        if self.force_adapter_config.fusion != "state_concat":
            return super().prepare_state(batch)
        state = torch.cat([batch[OBS_STATE], self._force(batch).to(batch[OBS_STATE].dtype)], dim=-1)
        return pad_vector(state, self.config.max_state_dim)

    def _model_force(self, batch: dict[str, Tensor]):
        """The model's force for one call: only FVLMoE's model takes it (``none`` ignores the force)."""
        if self.force_adapter_config.fusion != "fvlmoe":
            return contextlib.nullcontext()
        return self.model.force_input(self._force(batch))

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        with self._model_force(batch):
            loss, info = super().forward(batch, reduction)
        cfg = self.force_adapter_config
        if cfg.fusion == "fvlmoe" and (cfg.load_balance_coef > 0 or cfg.router_z_loss_coef > 0):
            out = self.model.last_adapter_output
            loss = loss + out.aux_loss
            info["action_loss"] = info["loss"]
            info["loss"] = loss.mean().item()
            info["force_adapter/load_balance_loss"] = out.load_balance_loss.item()
            info["force_adapter/router_z_loss"] = out.router_z_loss.item()
        return loss, info

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """pi0's action chunk; refused if it is not finite (an absurd force reading overflows the adapter)."""
        with self._model_force(batch):
            actions = super().predict_action_chunk(batch, **kwargs)
        if not bool(torch.isfinite(actions).all()):
            force = batch.get(self.force_adapter_config.force_key)
            largest = f"; the largest |force| value is {force.abs().max().item():.3g}" if isinstance(force, Tensor) else ""
            raise ValueError(f"the predicted actions are not finite{largest}: check the force reading and its normalization")
        return actions

    def _save_pretrained(self, save_directory: Path, state_dict: dict[str, Tensor] | None = None) -> None:
        """pi0's files plus ``force_adapter.json``; a wrapped `PI0Policy` or `SizedPI0Policy` is saved
        with its equal ``pi0_force`` config, so that ``lerobot-eval --policy.path`` loads it force-aware."""
        super()._save_pretrained(save_directory, state_dict)
        if not isinstance(self.config, PI0ForceConfig) and self.force_base_class in (PI0Policy, SizedPI0Policy):
            PI0ForceConfig.of_wrapped(self, self.force_adapter_config)._save_pretrained(Path(save_directory))
        (Path(save_directory) / CONFIG_FILE).write_text(self.force_adapter_config.to_json())

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, *, config: PreTrainedConfig | None = None, **kwargs):
        """Rebuild the base policy, wrap it with the saved adapter config and load every weight strictly.

        The way to load a checkpoint saved from a `wrap_policy`'d policy, in any process:
        ``ForceAwarePI0Policy.from_pretrained(path)`` rebuilds the policy class its config names
        (``pi0_force`` for a wrapped `PI0Policy`; a wrapped class's own ``from_pretrained``
        rebuilds its base class). Unlike LeRobot's loader, a missing or unexpected key is an error,
        never random weights.
        """
        source = str(pretrained_name_or_path)
        weights_file = checkpoint_file(source, SAFETENSORS_SINGLE_FILE, **kwargs)  # first: a clear error if absent
        config = config or PreTrainedConfig.from_pretrained(source, **hub_kwargs(kwargs))
        adapter_config = ForceAdapterConfig.from_json(checkpoint_file(source, CONFIG_FILE, **kwargs).read_text())
        base = getattr(cls, "force_base_class", None) or get_policy_class(config.type)
        if issubclass(base, ForceAwarePI0Policy):  # a class that attaches the adapter itself (pi0_force)
            return base.from_pretrained(source, config=config, **kwargs)
        policy = wrap_policy(base(config), adapter_config)
        weights = load_file(str(weights_file))
        load_strict(policy, weights, source)
        return policy.to(config.device).eval()
