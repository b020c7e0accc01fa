"""FSDP2 (LeRobot 0.7's sharded training): the force-aware types declare no wrap units, like LeRobot's own
pi0, pi05 and SmolVLA, so class-based sharding is refused at start-up naming what to pass; a checkpoint of
the config and the weights alone (a sharded run's DCP layout) is covered in the pi0 checkpoint tests."""

from types import SimpleNamespace

import pytest
from lerobot.distributed.factory import set_fsdp_wrap_modules
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy
from lerobot_policy_pi05_force.modeling_pi05_force import PI05ForcePolicy
from lerobot_policy_smolvla_force.modeling_smolvla_force import SmolVLAForcePolicy
from torch import nn


@pytest.mark.parametrize("policy_class", [PI0ForcePolicy, PI05ForcePolicy, SmolVLAForcePolicy])
def test_sharded_training_without_wrap_units_is_refused_naming_the_flag(policy_class):
    plugin = SimpleNamespace(min_num_params=0, transformer_cls_names_to_wrap=None)
    accelerator = SimpleNamespace(state=SimpleNamespace(fsdp_plugin=plugin))
    policy = policy_class.__new__(policy_class)  # the class is what LeRobot reads: no model needed
    nn.Module.__init__(policy)
    with pytest.raises(ValueError, match=r"declares no FSDP wrap units.*--accelerator.fsdp.wrap_modules"):
        set_fsdp_wrap_modules(accelerator, policy)
    plugin.transformer_cls_names_to_wrap = ["_PiGemmaDecoderLayerBase"]  # the user's own choice is kept
    set_fsdp_wrap_modules(accelerator, policy)
    assert plugin.transformer_cls_names_to_wrap == ["_PiGemmaDecoderLayerBase"]
