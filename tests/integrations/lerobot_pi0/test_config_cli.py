"""LeRobot's command-line parser shows why a ``--policy.*`` value is invalid (issue 9.3).

draccus replaces a ``ValueError`` raised while it builds a config with "Couldn't instantiate class
...", so every config check raises `ConfigError`; parsed in process, as ``lerobot-train`` does
(no postponed annotations here: LeRobot's parser reads the wrapped function's annotation as a class).
"""

import sys

import lerobot_policy_pi0_force  # noqa: F401  (registers pi0_force, as LeRobot's plugin discovery does)
import pytest
from lerobot.configs import parser
from lerobot.configs.train import TrainPipelineConfig


@parser.wrap()
def parse_train_flags(cfg: TrainPipelineConfig) -> TrainPipelineConfig:
    return cfg


def parse(monkeypatch, *flags: str) -> TrainPipelineConfig:
    argv = ["lerobot-train", "--policy.type=pi0_force", "--dataset.repo_id=local/x", "--policy.push_to_hub=false"]
    monkeypatch.setattr(sys, "argv", [*argv, *flags])
    return parse_train_flags()


@pytest.mark.parametrize(
    ("flag", "path", "message"),
    [
        ("--policy.force_adapter.top_k=5", "`force_adapter`", "top_k must be <= num_experts (4), got 5"),
        ("--policy.force_adapter.num_experts=0", "`force_adapter`", "num_experts must be a positive int, got 0"),
        ("--policy.force_adapter.load_balance_coef=-1", "`force_adapter`", "load_balance_coef must be >= 0, got -1"),
        ("--policy.force_adapter.router_jitter=1.5", "`force_adapter`", "router_jitter must be < 1"),
        ("--policy.depth=0", "`policy`", "depth must be a positive int, got 0"),
        ("--policy.n_action_steps=100", "`policy`", "n_action_steps (100) cannot be greater than chunk_size (50)"),
        ("--policy.text_tokenizer_name=other/tok", "`policy`", "differs from tokenizer='google/paligemma-3b-pt-224'"),
    ],
)
def test_an_invalid_value_prints_its_reason_and_path(monkeypatch, capsys, flag, path, message):
    with pytest.raises(SystemExit) as exited:
        parse(monkeypatch, flag)
    err = capsys.readouterr().err
    assert exited.value.code == 1
    assert message in err and path in err, err
    assert "Couldn't instantiate" not in err


def test_valid_nested_values_still_parse(monkeypatch):
    cfg = parse(monkeypatch, "--policy.force_adapter.top_k=2", "--policy.depth=3")
    assert cfg.policy.force_adapter.top_k == 2 and cfg.policy.depth == 3


def test_lerobots_text_tokenizer_name_follows_the_tokenizer(monkeypatch, tmp_path):
    """LeRobot 0.7's own pi0 processors read ``text_tokenizer_name``: they then use the same tokenizer."""
    cfg = parse(monkeypatch, f"--policy.tokenizer={tmp_path}")
    assert cfg.policy.text_tokenizer_name == cfg.policy.tokenizer == str(tmp_path.resolve())
