"""`PI0ForcePolicy` (``pi0_force``): LeRobot's pi0 with the force adapter, built from `PI0ForceConfig`.

The same force-aware pi0 that `wrap_policy` makes, as a class LeRobot can construct, save, load,
train with ``--peft.*`` and evaluate (`force_adapter_lerobot.registered`). ``from_pretrained``
accepts a ``pi0_force`` checkpoint or a plain pi0 one (LeRobot's or openpi's key names; then the
adapter starts fresh), and is strict about every other key.
"""

from __future__ import annotations

from pathlib import Path

from torch import Tensor

from force_adapter_lerobot.registered import RegisteredForcePolicy
from force_adapter_lerobot.weights import read_weights

from .configuration_pi0_force import PI0ForceConfig
from .force_aware import ForceAwarePI0Policy
from .host import PI0Host
from .sized_pi0 import SizedPI0Policy

_RENAMED = {"time_mlp_in.": "action_time_mlp_in.", "time_mlp_out.": "action_time_mlp_out."}  # openpi names
_VLM_EMBEDDINGS = "model.paligemma_with_expert.paligemma.model.language_model.embed_tokens.weight"
_VLM_HEAD = "model.paligemma_with_expert.paligemma.lm_head.weight"


class PI0ForcePolicy(RegisteredForcePolicy, ForceAwarePI0Policy, SizedPI0Policy):
    """pi0 whose action expert is guided by FVLMoE(VLM output, force); reads ``batch[config.force_key]``."""

    config_class = PI0ForceConfig
    name = "pi0_force"
    force_base_class = SizedPI0Policy
    host = PI0Host()
    base_type = "pi0"

    def base_state_dict(self, path: Path) -> dict[str, Tensor]:
        """A pi0 ``model.safetensors`` with keys in LeRobot's layout: an openpi-converted file (no
        ``model.`` prefix, ``time_mlp_*`` names) is mapped onto it, a LeRobot file is kept as it is."""
        state = read_weights(path)
        if any(key.startswith("model.") for key in state):
            return state
        state = {f"model.{key}": value for key, value in state.items()}
        for old, new in _RENAMED.items():
            state = {key.replace(f"model.{old}", f"model.{new}", 1): value for key, value in state.items()}
        if _VLM_EMBEDDINGS not in state and _VLM_HEAD in state:  # openpi ties them and stores the head only
            state[_VLM_EMBEDDINGS] = state[_VLM_HEAD]
        return state
