"""One unbatched observation, as a robot gives it, through each force-aware type's processors and
``select_action``: LeRobot's batching step leaves ``observation.force`` alone, ours batches it, and
the force is normalized with the type's mode (pi05: quantiles, as its state)."""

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
    return {"mean": torch.full((dim,), 1.0), "std": torch.full((dim,), 2.0), "min": torch.full((dim,), -4.0),
            "max": torch.full((dim,), 6.0), "q01": torch.full((dim,), -3.0), "q99": torch.full((dim,), 5.0)}  # fmt: skip


NORMALIZED = {  # the force as each type's default force_normalization maps it (LeRobot's formulas)
    "MEAN_STD": lambda f: (f - 1.0) / 2.0,
    "QUANTILES": lambda f: 2 * (f + 3.0) / 8.0 - 1,
}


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
    expected = NORMALIZED[policy.config.force_normalization.value](observation["observation.force"])
    torch.testing.assert_close(batch["observation.force"][0], expected, rtol=1e-4, atol=1e-4)
    action = postprocess(policy.select_action(batch))
    assert action.shape == (1, ACTION) and torch.isfinite(action).all()
