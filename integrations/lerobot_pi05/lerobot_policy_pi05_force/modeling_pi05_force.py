"""`PI05ForcePolicy` (``pi05_force``): LeRobot's pi05 with the force adapter, built from `PI05ForceConfig`.

The same force-aware pi05 that `wrap_policy` makes, as a class LeRobot can construct, save, load,
train with ``--peft.*`` and evaluate (`force_adapter_lerobot.registered`). ``from_pretrained``
accepts a ``pi05_force`` checkpoint or a pi05 one (with pi05's own key fix-ups, openpi's names
included; then the adapter starts fresh), and is strict about every other key.
"""

from __future__ import annotations

from pathlib import Path

from torch import Tensor

from force_adapter_lerobot.registered import RegisteredForcePolicy
from force_adapter_lerobot.weights import read_weights

from .configuration_pi05_force import PI05ForceConfig
from .force_aware import ForceAwarePI05Policy
from .host import PI05Host
from .sized_pi05 import SizedPI05Policy


class PI05ForcePolicy(RegisteredForcePolicy, ForceAwarePI05Policy, SizedPI05Policy):
    """pi05 whose action expert is guided by FVLMoE(VLM output, force); reads ``batch[config.force_key]``."""

    config_class = PI05ForceConfig
    name = "pi05_force"
    force_base_class = SizedPI05Policy
    host = PI05Host()
    base_type = "pi05"

    def base_state_dict(self, path: Path) -> dict[str, Tensor]:
        """pi05's weights as `PI05Policy.from_pretrained` maps them (its key fix-ups, then the
        ``model.`` prefix for a file without it: openpi's), without its fallback to random weights."""
        fixed = self._fix_pytorch_state_dict_keys(read_weights(path), self.config)
        if any(key.startswith("model.") for key in fixed):  # LeRobot's layout (ours: training_rng.* too)
            return fixed
        return {f"model.{key}": value for key, value in fixed.items()}
