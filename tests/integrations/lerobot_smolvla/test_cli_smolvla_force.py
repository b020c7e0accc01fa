"""``lerobot-train`` / ``lerobot-eval`` with ``--policy.type=smolvla_force``, offline, from a tiny SmolVLA checkpoint.

SmolVLA's training batches carry every observation with a time axis ([B, 1, ...]), the force
included; the runs below train on them, resume exactly and evaluate on the test env.
"""

from __future__ import annotations

import pytest
import torch
from cli import accelerate_launch, assert_resumes_exactly, eval_on_force_test_env, host_assets, run, train_argv
from safetensors.torch import load_file


@pytest.fixture(scope="module")
def assets(tmp_path_factory) -> dict:
    return host_assets(tmp_path_factory.mktemp("cli_smolvla"), "smolvla")


def train_args(assets: dict, output, *extra: str) -> list[str]:
    return train_argv("smolvla", assets["smolvla"], assets["dataset"], output, *extra)


@pytest.fixture(scope="module")
def trained(assets):
    output = assets["root"] / "run"
    return output, run(train_args(assets, output), assets["root"])


def test_lerobot_train_starts_from_the_smolvla_checkpoint_and_trains_the_adapter(trained, assets):
    output, log = trained
    assert "'type': 'smolvla_force'" in log and len([line for line in log.splitlines() if " step:" in line]) == 4
    weights = load_file(output / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors")
    assert int(weights["training_rng.step"]) == 4 and weights["model.force_adapter.out_proj.weight"].abs().sum() > 0
    base = assets["base"].state_dict()
    vlm = "model.vlm_with_expert.vlm.model.text_model.layers.0.self_attn.q_proj.weight"
    assert torch.equal(weights[vlm], base[vlm])  # loaded from the checkpoint, and frozen (train_expert_only)


def test_resume_continues_to_the_same_weights_as_the_uninterrupted_run(trained, assets):
    log = assert_resumes_exactly(trained[0], assets["root"])
    assert "step:3" in log and "step:1 " not in log


def test_lerobot_eval_runs_the_checkpoint_on_an_env_with_force(trained, assets):
    checkpoint = trained[0] / "checkpoints" / "000004" / "pretrained_model"
    output = assets["root"] / "eval"
    info, _ = eval_on_force_test_env(checkpoint, output, assets["root"])
    assert info["overall"]["n_episodes"] == 1


def test_two_process_ddp_under_accelerate_launch(assets):
    output = assets["root"] / "ddp"
    args = [a for a in train_args(assets, output, "--steps=2") if not a.startswith(("--batch_size", "--steps=4"))]
    log = accelerate_launch([*args, "--batch_size=1"], assets["root"])
    assert (
        "Effective batch size: 1 x 2 dp workers x 1 grad accum = 2" in log
        and len([line for line in log.splitlines() if " step:" in line]) == 2
    )
    weights = load_file(output / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors")
    assert weights["model.force_adapter.out_proj.weight"].abs().sum() > 0
