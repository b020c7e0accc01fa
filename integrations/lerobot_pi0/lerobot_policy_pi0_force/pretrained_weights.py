"""Strict loading of pi0 weights: every key must match, or the load fails naming the keys.

LeRobot's loader returns random weights when ``model.safetensors`` fails to load; a user who
starts force fine-tuning from a pi0 checkpoint must instead learn at once that the checkpoint
does not fit. The only keys allowed to be absent are the force adapter's, and only when the
checkpoint is a plain pi0 (it has none of them): then the adapter keeps its fresh initialization.
"""

from __future__ import annotations

from pathlib import Path

from huggingface_hub import hf_hub_download
from safetensors.torch import load_file
from torch import Tensor, nn

FORCE_CONFIG_FILE = "force_adapter.json"  # what a force-aware checkpoint holds besides pi0's files
PEFT_CONFIG_FILE = "adapter_config.json"  # what a LoRA checkpoint holds instead of model.safetensors
_HUB_ARGS = ("revision", "cache_dir", "token", "local_files_only", "force_download", "proxies")
_RENAMED = {"time_mlp_in.": "action_time_mlp_in.", "time_mlp_out.": "action_time_mlp_out."}  # openpi names
_VLM_EMBEDDINGS = "model.paligemma_with_expert.paligemma.model.language_model.embed_tokens.weight"
_VLM_HEAD = "model.paligemma_with_expert.paligemma.lm_head.weight"


def hub_kwargs(kwargs: dict) -> dict:
    """The hub download options among ``from_pretrained``'s keyword arguments."""
    return {k: v for k, v in kwargs.items() if k in _HUB_ARGS and v is not None}


def checkpoint_file(source: str | Path, filename: str, **kwargs) -> Path:
    """``filename`` of a checkpoint given as a local folder or a hub repo id."""
    if Path(source).is_dir():
        path = Path(source) / filename
        if not path.is_file():
            if (Path(source) / PEFT_CONFIG_FILE).is_file():
                raise FileNotFoundError(
                    f"{source} is a LoRA checkpoint ({PEFT_CONFIG_FILE}, no {filename}): load its base policy, then "
                    "the LoRA weights with peft.PeftModel.from_pretrained(policy, path) (force_adapter.lora.load_lora)"
                )
            raise FileNotFoundError(f"{source} has no {filename}; is it a checkpoint of this policy type?")
        return path
    if _looks_local(str(source)):
        raise FileNotFoundError(f"checkpoint folder {source} does not exist")
    return Path(hf_hub_download(str(source), filename, **hub_kwargs(kwargs)))


def _looks_local(source: str) -> bool:
    """A path rather than a hub repo id (``namespace/name``)."""
    return source.startswith(("/", ".", "~")) or source.count("/") != 1


def pi0_state_dict(path: Path) -> dict[str, Tensor]:
    """A pi0 ``model.safetensors`` with keys in LeRobot's layout: an openpi-converted file (no
    ``model.`` prefix, ``time_mlp_*`` names) is mapped onto it, a LeRobot file is kept as it is."""
    state = load_file(str(path))
    if any(key.startswith("model.") for key in state):
        return state
    state = {f"model.{key}": value for key, value in state.items()}
    for old, new in _RENAMED.items():
        state = {key.replace(f"model.{old}", f"model.{new}", 1): value for key, value in state.items()}
    if _VLM_EMBEDDINGS not in state and _VLM_HEAD in state:  # openpi ties them and stores the head only
        state[_VLM_EMBEDDINGS] = state[_VLM_HEAD]
    return state


def load_strict(
    policy: nn.Module, state: dict[str, Tensor], source: str, optional_prefixes: tuple[str, ...] = ()
) -> None:
    """Load ``state`` into ``policy``; raise KeyError on any missing or unexpected key, ValueError on
    a weight that is not finite (NaN or inf would train to NaN without an error).

    The keys under each of ``optional_prefixes`` may be missing, but only all of them at once (a
    checkpoint made before they existed); a size mismatch raises torch's RuntimeError naming the key.
    """
    not_finite = sorted(k for k, v in state.items() if v.is_floating_point() and not bool(v.isfinite().all()))
    if not_finite:
        raise ValueError(
            f"checkpoint {source} has non-finite (NaN or inf) values in {len(not_finite)} weights {not_finite[:5]} "
            "(no weight was loaded)"
        )
    expected = policy.state_dict()
    missing = sorted(set(expected) - set(state) - _aliased(policy, set(state)))
    unexpected = sorted(set(state) - set(expected))
    for prefix in optional_prefixes:
        if not any(key.startswith(prefix) for key in state):
            missing = [key for key in missing if not key.startswith(prefix)]
    if missing or unexpected:
        raise KeyError(
            f"checkpoint {source} does not match {type(policy).__name__}: {len(missing)} missing keys "
            f"{missing[:5]}, {len(unexpected)} unexpected keys {unexpected[:5]} (no weight was loaded)"
        )
    policy.load_state_dict(state, strict=False)


def _aliased(policy: nn.Module, present: set[str]) -> set[str]:
    """State-dict keys that share storage with a present key (tied weights are saved once)."""
    by_storage: dict[int, list[str]] = {}
    for key, tensor in policy.state_dict(keep_vars=True).items():
        if tensor.device.type != "meta":
            by_storage.setdefault(tensor.untyped_storage().data_ptr(), []).append(key)
    return {key for keys in by_storage.values() if present & set(keys) for key in keys}
