"""LoRA fine-tuning of a force-aware policy through PEFT, with the force adapter trained in full.

PEFT freezes every parameter that is neither LoRA nor in ``modules_to_save``: a force adapter left
out of that list would stay at its zero initialization, and `PeftModel.from_pretrained` drops the
weights of modules the policy lacks without a word. These helpers list the adapter's modules for
the user (the host integration names them), save adapter-only checkpoints and load them strictly.

    peft_model = apply_lora(wrap_policy(policy), r=16)   # train peft_model
    save_lora(peft_model, "ckpt")                          # LoRA + force adapter weights only
    peft_model = load_lora(wrap_policy(fresh_policy, same_config), "ckpt")
    deployable = merge_lora(peft_model)                    # plain policy, LoRA merged in

PEFT is imported on first use: the core depends only on torch.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from torch import nn

from .config import ForceAdapterConfig
from .hosts import PolicyHost, find_host

if TYPE_CHECKING:
    from peft import LoraConfig, PeftConfig, PeftModel

ADAPTER_WEIGHTS_FILE = "adapter_model.safetensors"
ADAPTER_CONFIG_FILE = "force_adapter.json"


def _peft():
    try:
        import peft
    except ImportError as error:
        raise ImportError("force_adapter.lora needs PEFT: pip install 'peft>=0.17'") from error
    return peft


def _wrapped_host(policy: nn.Module) -> PolicyHost:
    host = find_host(policy)
    if not host.is_wrapped(policy):
        raise ValueError(
            f"{type(policy).__name__} has no force adapter; call force_adapter.wrap_policy(policy, config) "
            "before adding LoRA or loading a LoRA + force-adapter checkpoint"
        )
    return host


def lora_config(
    policy: nn.Module,
    *,
    r: int = 16,
    lora_alpha: int | None = None,
    target_modules: str | list[str] | None = None,
    lora_dropout: float = 0.0,
    **kwargs: Any,
) -> LoraConfig:
    """A `peft.LoraConfig` for a wrapped ``policy``: the host's default targets unless given,
    ``lora_alpha = r`` unless given, and the adapter's modules in ``modules_to_save``."""
    host = _wrapped_host(policy)
    extra = kwargs.pop("modules_to_save", None) or []
    config = _peft().LoraConfig(
        r=r,
        lora_alpha=lora_alpha if lora_alpha is not None else r,
        target_modules=target_modules if target_modules is not None else host.default_lora_targets(policy),
        lora_dropout=lora_dropout,
        modules_to_save=list(extra),
        **kwargs,
    )
    return with_adapter_trained(config, policy)


def with_adapter_trained(config: PeftConfig, policy: nn.Module) -> PeftConfig:
    """A copy of ``config`` whose ``modules_to_save`` also holds the adapter's modules (first)."""
    required = _wrapped_host(policy).full_training_modules(policy)
    return dataclasses.replace(config, modules_to_save=with_required(required, config.modules_to_save or []))


def with_required(required: list[str], given: list[str]) -> list[str]:
    """``required`` followed by the names of ``given`` not already in it."""
    return [*required, *(name for name in given if name not in required)]


def apply_lora(policy: nn.Module, config: PeftConfig | None = None, **lora_kwargs: Any) -> PeftModel:
    """``get_peft_model`` on a wrapped ``policy``; ``config`` defaults to `lora_config(policy, **lora_kwargs)`."""
    if config is not None and lora_kwargs:
        raise TypeError(f"pass either config or LoRA keyword arguments, not both (got {sorted(lora_kwargs)})")
    config = with_adapter_trained(config, policy) if config is not None else lora_config(policy, **lora_kwargs)
    return _peft().get_peft_model(policy, config)


def save_lora(model: PeftModel, directory: str | Path) -> None:
    """Write the LoRA and force-adapter weights, the PEFT config and the adapter's config
    (``force_adapter.json``; no base weights) to ``directory``."""
    policy = model.get_base_model()
    model.save_pretrained(str(directory), save_embedding_layers=False)
    (Path(directory) / ADAPTER_CONFIG_FILE).write_text(_wrapped_host(policy).adapter_config(policy).to_json())


def load_lora(policy: nn.Module, directory: str | Path, *, is_trainable: bool = False) -> PeftModel:
    """Load a `save_lora` checkpoint onto a wrapped ``policy``; every saved weight must find its place.

    Raises ValueError if ``policy`` has no force adapter, if it was wrapped with a config other
    than the checkpoint's (every field counts: ``top_k``, ``injection`` or ``router_jitter`` change the
    actions without changing a weight's shape), or if the checkpoint's weights and the model's
    LoRA + adapter weights differ by any key.
    """
    host = _wrapped_host(policy)
    _check_same_adapter(Path(directory), host.adapter_config(policy))
    peft = _peft()
    from safetensors import safe_open

    model = peft.PeftModel.from_pretrained(policy, str(directory), is_trainable=is_trainable)
    with safe_open(str(Path(directory) / ADAPTER_WEIGHTS_FILE), framework="pt") as saved:
        saved_keys = set(saved.keys())
    expected_keys = set(peft.get_peft_model_state_dict(model, save_embedding_layers=False))
    if saved_keys != expected_keys:
        raise ValueError(
            f"LoRA checkpoint {directory} does not match the policy: "
            f"keys it has that the policy lacks {sorted(saved_keys - expected_keys)[:8]}, "
            f"keys the policy has that it lacks {sorted(expected_keys - saved_keys)[:8]}"
        )
    return model


def _check_same_adapter(directory: Path, config: ForceAdapterConfig) -> None:
    path = directory / ADAPTER_CONFIG_FILE
    if not path.is_file():
        raise ValueError(
            f"LoRA checkpoint {directory} has no {ADAPTER_CONFIG_FILE}; save it with force_adapter.lora.save_lora"
        )
    saved, given = ForceAdapterConfig.from_json(path.read_text()).to_dict(), config.to_dict()
    differ = {name: (saved[name], given[name]) for name in saved if saved[name] != given[name]}
    if differ:
        details = ", ".join(f"{name}: checkpoint {a!r}, policy {b!r}" for name, (a, b) in differ.items())
        raise ValueError(f"LoRA checkpoint {directory} was saved with another force-adapter config ({details}); "
                         f"wrap the policy with the checkpoint's config ({path})")  # fmt: skip


def merge_lora(model: PeftModel) -> nn.Module:
    """Fold LoRA into the base weights and return the plain force-aware policy (trained adapter in place)."""
    return model.merge_and_unload()
