"""One unbatched observation, as a robot gives it, through each force-aware type's processors and
``select_action``: LeRobot's batching step leaves ``observation.force`` alone, ours batches it."""

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.factory import make_pre_post_processors
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForceConfig, PI0ForcePolicy
from lerobot_policy_pi05_force.modeling_pi05_force import PI05ForceConfig, PI05ForcePolicy
from lerobot_policy_smolvla_force.modeling_smolvla_force import SmolVLAForceConfig, SmolVLAForcePolicy
from offline_assets import install_tokenizer

from force_adapter_lerobot.testing import ACTION, CAMERAS, STATE, tiny_settings

TYPES = {"pi0_force": (PI0ForceConfig, PI0ForcePolicy), "pi05_force": (PI05ForceConfig, PI05ForcePolicy),
         "smolvla_force": (SmolVLAForceConfig, SmolVLAForcePolicy)}  # fmt: skip


def stats(dim: int) -> dict:
    return {"mean": torch.zeros(dim), "std": torch.ones(dim), "min": -torch.ones(dim), "max": torch.ones(dim),
            "q01": -torch.ones(dim), "q99": torch.ones(dim)}  # fmt: skip


@pytest.mark.parametrize("policy_type", sorted(TYPES))
def test_a_single_unbatched_observation_gives_one_action(policy_type):
    install_tokenizer()
    config_class, policy_class = TYPES[policy_type]
    settings = tiny_settings()
    if policy_type == "smolvla_force":
        settings["num_steps"] = settings.pop("num_inference_steps")
    settings["input_features"]["observation.force"] = PolicyFeature(FeatureType.ENV, (6,))
    torch.manual_seed(0)
    policy = policy_class(config_class.tiny(**settings)).eval()
    dataset_stats = {"observation.state": stats(STATE), "observation.force": stats(6), "action": stats(ACTION)}
    dataset_stats |= {camera: {"mean": torch.zeros(3, 1, 1), "std": torch.ones(3, 1, 1)} for camera in CAMERAS}
    preprocess, postprocess = make_pre_post_processors(policy.config, dataset_stats=dataset_stats)
    observation = {camera: torch.rand(3, 56, 56) for camera in CAMERAS}
    observation |= {
        "observation.state": torch.randn(STATE),
        "observation.force": torch.randn(6),
        "task": "press the button",
    }
    batch = preprocess(observation)
    assert batch["observation.force"].shape == (1, 6)
    action = postprocess(policy.select_action(batch))
    assert action.shape == (1, ACTION) and torch.isfinite(action).all()
