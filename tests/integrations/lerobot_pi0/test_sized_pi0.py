"""`SizedPI0Config` at its defaults builds exactly LeRobot's full pi0 (checked on the meta device)."""

import pytest
import torch
from lerobot.policies.pi0.configuration_pi0 import PI0Config
from lerobot.policies.pi0.modeling_pi0 import PI0Pytorch
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Config, SizedPI0Pytorch

from force_adapter import ConfigError
from force_adapter_lerobot.paligemma.backbone import SIZE_FIELDS, model_sizes


def test_default_sizes_reproduce_the_full_pi0_state_dict():
    with torch.device("meta"):
        reference = PI0Pytorch(PI0Config(device="cpu"))
        sized = SizedPI0Pytorch(SizedPI0Config(device="cpu"))
    shapes = {k: tuple(v.shape) for k, v in reference.state_dict().items()}
    assert {k: tuple(v.shape) for k, v in sized.state_dict().items()} == shapes
    assert sum(p.numel() for p in sized.parameters()) == sum(p.numel() for p in reference.parameters())


def test_model_sizes_reads_the_sizes_of_lerobots_pi0_and_of_a_sized_one():
    with torch.device("meta"):
        reference = PI0Pytorch(PI0Config(device="cpu"))
        tiny = SizedPI0Config.tiny(device="cpu", vision_depth=3, num_kv_heads=2)
        sized = SizedPI0Pytorch(tiny)
    assert model_sizes(reference.paligemma_with_expert) == {
        name: getattr(SizedPI0Config(device="cpu"), name) for name in SIZE_FIELDS
    }
    assert model_sizes(sized.paligemma_with_expert) == {name: getattr(tiny, name) for name in SIZE_FIELDS}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"vlm_width": 0}, "vlm_width must be a positive int, got 0"),
        ({"num_kv_heads": 3}, r"num_kv_heads must divide the 8 attention heads, got 3"),
        ({"vision_width": 30, "vision_heads": 4}, r"vision_width \(30\) must be divisible by vision_heads \(4\)"),
        ({"image_resolution": (50, 50)}, r"image_resolution \(50, 50\) must be a multiple of vision_patch_size \(14\)"),
    ],
)
def test_invalid_sizes_are_rejected(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        SizedPI0Config.tiny(**kwargs)
