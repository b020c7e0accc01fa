"""``lerobot-train`` / ``lerobot-eval`` with ``--policy.type=pi05_force``, offline, from a tiny pi05 checkpoint.

One tiny dataset and one tiny pi05 checkpoint (saved with pi05's own processors) serve every run.
"""

from __future__ import annotations

import json

import pytest
import torch
from cli import assert_resumes_exactly, eval_on_force_test_env, host_assets, run, train_argv
from lerobot.configs.types import FeatureType, PolicyFeature
from offline_assets import tiny_settings
from safetensors.torch import load_file


@pytest.fixture(scope="module")
def assets(tmp_path_factory) -> dict:
    return host_assets(tmp_path_factory.mktemp("cli_pi05"), "pi05")


def train_args(assets: dict, output, *extra: str) -> list[str]:
    return train_argv("pi05", assets["pi05"], assets["dataset"], output, *extra)


@pytest.fixture(scope="module")
def trained(assets):
    output = assets["root"] / "run"
    log = run(train_args(assets, output, "--policy.force_adapter.load_balance_coef=0.01"), assets["root"])
    return output, log


def test_lerobot_train_starts_from_the_pi05_checkpoint_and_trains_the_adapter(trained, assets):
    output, log = trained
    assert "'type': 'pi05_force'" in log
    steps = [line for line in log.splitlines() if " step:" in line]
    assert len(steps) == 4 and all("action_loss:" in s and "force_adapter/load_balance_loss:" in s for s in steps)
    checkpoint = output / "checkpoints" / "000004" / "pretrained_model"
    config = json.loads((checkpoint / "config.json").read_text())
    assert config["type"] == "pi05_force" and config["force_normalization"] == "QUANTILES"
    weights = load_file(checkpoint / "model.safetensors")
    assert int(weights["training_rng.step"]) == 4 and weights["model.force_adapter.out_proj.weight"].abs().sum() > 0
    assert "model.time_mlp_in.weight" in weights and not any("state_proj" in key for key in weights)


def test_the_pi05_checkpoint_is_loaded_strictly_with_the_adapter_fresh(assets):
    from lerobot_policy_pi05_force.configuration_pi05_force import PI05ForceConfig
    from lerobot_policy_pi05_force.modeling_pi05_force import PI05ForcePolicy

    base = assets["base"]
    features = {**base.config.input_features, "observation.force": PolicyFeature(FeatureType.ENV, (6,))}
    config = PI05ForceConfig(
        **tiny_settings("pi05"), input_features=features, output_features=base.config.output_features
    )
    policy = PI05ForcePolicy.from_pretrained(assets["pi05"], config=config)
    loaded = policy.state_dict()
    assert all(torch.equal(loaded[key], value) for key, value in base.state_dict().items())
    assert policy.model.force_adapter.out_proj.weight.abs().sum() == 0  # fresh: zero-initialized


def test_resume_continues_to_the_same_weights_as_the_uninterrupted_run(trained, assets):
    log = assert_resumes_exactly(trained[0], assets["root"])
    assert "step:3" in log and "step:1 " not in log


def test_lerobot_eval_runs_the_checkpoint_on_an_env_with_force(trained, assets):
    checkpoint = trained[0] / "checkpoints" / "000004" / "pretrained_model"
    output = assets["root"] / "eval"
    info, _ = eval_on_force_test_env(checkpoint, output, assets["root"])
    assert info["overall"]["n_episodes"] == 1 and 0.0 <= info["overall"]["pc_success"] <= 100.0
    assert len(list((output / "videos").rglob("*.mp4"))) == 1


def test_state_concat_writes_the_normalized_force_into_the_prompt_beside_the_state(assets):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.constants import OBS_STATE

    output = assets["root"] / "state_concat"
    run(train_args(assets, output, "--policy.force_adapter.fusion=state_concat", "--steps=2"), assets["root"])
    from lerobot_policy_pi05_force.modeling_pi05_force import PI05ForcePolicy

    checkpoint = output / "checkpoints" / "000002" / "pretrained_model"
    policy, preprocessor, _ = PI05ForcePolicy.from_pretrained_with_processors(checkpoint)
    assert not hasattr(policy.model, "force_adapter")
    frame = LeRobotDataset("local/force_tiny", root=assets["dataset"])[3]
    batch = {k: v[None] if isinstance(v, torch.Tensor) else [v] if isinstance(v, str) else v for k, v in frame.items()}
    prompts = [t for t in preprocessor.step_through(batch) if OBS_STATE in t.get("observation", {})]
    prompt = next(
        t["complementary_data"]["task"][0] for t in prompts if "State:" in str(t["complementary_data"]["task"])
    )
    bins = prompt.split("State: ")[1].split(";")[0].split()
    assert len(bins) == 4 + 6  # the 4 state values, then the 6 force values
    with pytest.raises(KeyError, match="the policy reads 'observation.force', but the observation has only"):
        preprocessor({k: v for k, v in batch.items() if k != "observation.force"})  # refused before the prompt


def test_lora_training_targets_pi05s_own_modules(assets):
    output = assets["root"] / "lora"
    run(train_args(assets, output, "--peft.method_type=LORA", "--peft.r=4", "--steps=2"), assets["root"])
    checkpoint = output / "checkpoints" / "000002" / "pretrained_model"
    saved = load_file(checkpoint / "adapter_model.safetensors")
    base = json.loads((checkpoint / "adapter_config.json").read_text())["base_model_name_or_path"]
    assert base == str(assets["pi05"])  # what lerobot-eval rebuilds the base policy from
    assert any(".time_mlp_in.lora_A" in key for key in saved) and any(".gemma_expert." in key for key in saved)
    assert saved["base_model.model.model.force_adapter.out_proj.weight"].abs().sum() > 0
