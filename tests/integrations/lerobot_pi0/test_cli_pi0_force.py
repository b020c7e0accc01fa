"""``lerobot-train`` / ``lerobot-eval`` / ``accelerate launch`` with ``--policy.type=pi0_force``, offline.

One tiny dataset (images, state, force, actions), one tiny pi0 checkpoint and a local tokenizer
serve every run; each CLI run takes 10-25 s on one core, so the runs are few and shared.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch
from cli import accelerate_launch, assert_resumes_exactly, eval_on_force_test_env, host_assets, run, train_argv
from offline_assets import make_force_dataset, make_state_wrench_dataset
from safetensors.torch import load_file


@pytest.fixture(scope="module")
def assets(tmp_path_factory) -> dict:
    return host_assets(tmp_path_factory.mktemp("cli"), "pi0")


def train_args(assets: dict[str, Path], output: Path, *extra: str, dataset: Path | None = None) -> list[str]:
    return train_argv("pi0", assets["pi0"], dataset or assets["dataset"], output, *extra)


@pytest.fixture(scope="module")
def trained(assets) -> tuple[Path, str]:
    """4 steps from the pi0 checkpoint with the router losses on; checkpoints at steps 2 and 4."""
    output = assets["root"] / "run"
    log = run(train_args(assets, output, "--policy.force_adapter.load_balance_coef=0.01"), assets["root"])
    return output, log


def test_lerobot_train_discovers_the_plugin_trains_logs_and_saves(trained):
    output, log = trained
    assert "'type': 'pi0_force'" in log  # draccus knew the type: LeRobot imported the plugin by itself
    steps = [line for line in log.splitlines() if " step:" in line]
    assert len(steps) == 4
    assert all("loss:" in s and "action_loss:" in s and "force_adapter/load_balance_loss:" in s for s in steps)
    checkpoint = output / "checkpoints" / "000004" / "pretrained_model"
    config = json.loads((checkpoint / "config.json").read_text())
    assert config["type"] == "pi0_force" and config["force_adapter"]["load_balance_coef"] == 0.01
    weights = load_file(checkpoint / "model.safetensors")
    assert "model.force_adapter.out_proj.weight" in weights and int(weights["training_rng.step"]) == 4
    assert weights["model.force_adapter.out_proj.weight"].abs().sum() > 0  # the adapter trained from zero


def test_force_augmentation_acts_on_lerobot_trains_batches(trained, assets):
    """The nested flag reaches the preprocessor, and its faults change what the very same run trains."""
    output = assets["root"] / "augmented"
    extra = ("--policy.force_adapter.load_balance_coef=0.01", "--policy.force_adapter.augmentation.force_noise=5.0")
    run(train_args(assets, output, *extra, "--steps=2"), assets["root"])
    config = json.loads((output / "checkpoints" / "000002" / "pretrained_model" / "config.json").read_text())
    assert config["force_adapter"]["augmentation"]["force_noise"] == 5.0
    plain, augmented = (
        load_file(run_dir / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors")
        for run_dir in (trained[0], output)
    )
    assert not torch.equal(
        plain["model.force_adapter.out_proj.weight"], augmented["model.force_adapter.out_proj.weight"]
    )


def test_a_run_resumed_across_an_epoch_continues_to_the_same_weights(assets):
    """Issue 27 item 2: a resumed demo training (many epochs) gave another result. One 12-frame episode at
    batch 2 is an epoch of 6 steps: resumed at step 4, the run reshuffles at step 6 as the uninterrupted one."""
    dataset = assets["root"] / "one_episode"
    if not dataset.exists():
        make_force_dataset(dataset, episodes=1, seed=5)
    output = assets["root"] / "epochs"
    run(train_args(assets, output, "--steps=8", "--save_freq=4", "--policy.force_adapter.load_balance_coef=0.01",
                   dataset=dataset), assets["root"])  # fmt: skip
    log = assert_resumes_exactly(output, assets["root"], resume_from=4, end=8)
    assert "step:7" in log and "epch:1" in log and "step:3 " not in log


def test_from_pretrained_rebuilds_config_adapter_and_processors(trained, assets):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy

    checkpoint = trained[0] / "checkpoints" / "000004" / "pretrained_model"
    policy, preprocessor, postprocessor = PI0ForcePolicy.from_pretrained_with_processors(checkpoint)
    assert policy.config.force_adapter.load_balance_coef == 0.01
    saved = load_file(checkpoint / "model.safetensors")
    assert torch.equal(
        policy.state_dict()["model.force_adapter.out_proj.weight"], saved["model.force_adapter.out_proj.weight"]
    )

    dataset = LeRobotDataset("local/force_tiny", root=assets["dataset"])
    frame = dataset[3]
    stats = dataset.meta.stats["observation.force"]
    batch = preprocessor(
        {k: v[None] if isinstance(v, torch.Tensor) else v for k, v in frame.items()}
    )  # as lerobot-record
    expected = (frame["observation.force"] - torch.as_tensor(stats["mean"])) / (torch.as_tensor(stats["std"]) + 1e-8)
    torch.testing.assert_close(batch["observation.force"][0], expected.float(), rtol=1e-5, atol=1e-6)
    actions = postprocessor(policy.select_action(batch))
    assert actions.shape == (1, 4) and torch.isfinite(actions).all()


def test_lerobot_eval_loads_a_wrapped_pi0_checkpoint_force_aware(assets):
    """A user's own loop: a pi0 checkpoint, `wrap_policy`, `save_pretrained` beside the processors used."""
    from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy

    from force_adapter import ForceAdapterConfig, wrap_policy

    checkpoint = assets["root"] / "wrapped"
    policy = wrap_policy(SizedPI0Policy.from_pretrained(assets["pi0"]), ForceAdapterConfig(zero_init_output=False))
    policy.save_pretrained(checkpoint)
    for processor_file in assets["pi0"].glob("policy_*processor*"):
        shutil.copy(processor_file, checkpoint)
    shutil.copytree(assets["pi0"] / "tokenizer", checkpoint / "tokenizer")  # the preprocessor's saved artifact
    output = assets["root"] / "eval_wrapped"
    info, log = eval_on_force_test_env(checkpoint, output, assets["root"])
    assert "'job_name': 'force_test_pi0_force'" in log  # LeRobot built the type from config.json: pi0_force
    assert "Could not load state dict" not in log
    assert info["overall"]["n_episodes"] == 1


def test_lora_training_saves_only_lora_and_adapter_weights_and_reloads(assets):
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies.factory import make_policy
    from peft import PeftModel

    output = assets["root"] / "lora"
    log = run(
        train_args(assets, output, "--peft.method_type=LORA", "--peft.r=4", "--policy.optimizer_lr=1e-2"),
        assets["root"],
    )
    learnable = int(log.split("num_learnable_params=")[1].split()[0])
    total = int(log.split("num_total_params=")[1].split()[0])
    assert learnable < total / 4

    checkpoint = output / "checkpoints" / "000004" / "pretrained_model"
    assert not (checkpoint / "model.safetensors").exists()
    saved = load_file(checkpoint / "adapter_model.safetensors")
    not_lora = {k for k in saved if ".lora_" not in k}
    assert not_lora and all(".force_adapter." in k or ".training_rng." in k for k in not_lora), sorted(not_lora)[:5]
    assert any(".gemma_expert." in k for k in saved) and any(".language_model." in k for k in saved)
    assert not any("vision_tower" in k for k in saved)
    assert saved["base_model.model.model.force_adapter.out_proj.weight"].abs().sum() > 0

    config = PreTrainedConfig.from_pretrained(checkpoint)
    config.pretrained_path = checkpoint
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    policy = make_policy(config, ds_meta=LeRobotDatasetMetadata("local/force_tiny", root=assets["dataset"]))
    assert isinstance(policy, PeftModel)
    state = policy.state_dict()
    for key, value in saved.items():
        loaded_key = key.replace(".lora_A.weight", ".lora_A.default.weight").replace(
            ".lora_B.weight", ".lora_B.default.weight"
        )
        loaded_key = loaded_key.replace(".force_adapter.", ".force_adapter.modules_to_save.default.")
        loaded_key = loaded_key.replace("training_rng.", "training_rng.modules_to_save.default.")
        assert torch.equal(state[loaded_key], value), key


def test_two_process_ddp_under_accelerate_launch_with_idle_experts(assets):
    # 8 experts, horizon 4, batch 1 per rank: each rank routes 4 tokens, so >= 4 experts idle every step.
    output = assets["root"] / "ddp"
    args = train_args(assets, output, "--policy.force_adapter.num_experts=8")
    args = [a for a in args if not a.startswith("--batch_size")] + ["--batch_size=1"]
    log = accelerate_launch(args, assets["root"])
    assert "Effective batch size: 1 x 2 dp workers x 1 grad accum = 2" in log
    assert len([line for line in log.splitlines() if " step:" in line]) == 4
    weights = load_file(output / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors")
    assert weights["model.force_adapter.moe.router.weight"].shape == (8, 64)


def test_a_dataset_without_the_force_key_fails_at_start_up_listing_its_keys(assets):
    dataset = make_state_wrench_dataset(assets["root"] / "no_force")
    del dataset
    log = run(
        train_args(assets, assets["root"] / "no_force_run", dataset=assets["root"] / "no_force"),
        assets["root"],
        expect_ok=False,
    )
    assert "pi0_force reads the force from 'observation.force'" in log
    assert "'observation.images.front', 'observation.state'" in log
