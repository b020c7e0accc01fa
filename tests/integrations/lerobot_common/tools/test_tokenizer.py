"""A tokenizer built from a dataset's task strings, used by pi0_force's processors without the hub."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from lerobot.processor import PolicyProcessorPipeline
from lerobot_policy_pi0_force.processor_pi0_force import make_pi0_force_pre_post_processors
from lerobot_policy_pi0_force.testing import tiny_force_config as force_config
from offline_assets import TASK, make_force_dataset
from transformers import AutoTokenizer

from force_adapter import ConfigError
from force_adapter_lerobot.testing import tiny_stats
from force_adapter_lerobot.tools.tokenizer import build_tokenizer, main

STATS = tiny_stats()

BIN = Path(sys.executable).parent


def test_the_command_covers_every_task_word(tmp_path):
    make_force_dataset(tmp_path / "data", episodes=1)
    done = subprocess.run(
        [str(BIN / "force-adapter-build-tokenizer"), "--dataset-root", str(tmp_path / "data"), "--output",
         str(tmp_path / "tok")], capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"wrote {tmp_path / 'tok'}: {4 + len(set(TASK.split()))} tokens"
    tokenizer = AutoTokenizer.from_pretrained(tmp_path / "tok")
    ids = tokenizer(TASK + "\n")["input_ids"]
    assert len(ids) == len(TASK.split()) and tokenizer.unk_token_id not in ids
    assert tokenizer("peel the cucumber")["input_ids"][0] == tokenizer.unk_token_id


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--dataset-root", "{tmp}/none"], "is not a LeRobot dataset (no meta/info.json)"),
     (["--extra-text", "a b c d e"], "needs 9 tokens, more than --max-vocab 8")],
)  # fmt: skip
def test_bad_requests_name_the_flag(tmp_path, capsys, args, message):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main([*args, "--output", str(tmp_path / "tok"), "--max-vocab", "8"]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "tok").exists()


def test_an_existing_output_is_never_overwritten(tmp_path, capsys):
    """The tool overwrote an existing tokenizer: a policy trained with it would then read other token ids."""
    (tmp_path / "tok").mkdir()
    (tmp_path / "tok" / "tokenizer.json").write_text("mine")
    (tmp_path / "link").symlink_to(tmp_path / "gone")
    for output in ("tok", "link"):
        assert main(["--extra-text", "press the pump", "--output", str(tmp_path / output)]) == 2
        assert f"--output {tmp_path / output} already exists; choose a new folder" in capsys.readouterr().err
    assert (tmp_path / "tok" / "tokenizer.json").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "tok"]  # no scratch folder left


def test_pi0_force_tokenizes_with_a_local_tokenizer_that_reloads_from_anywhere(tmp_path, monkeypatch):
    build_tokenizer(["press the button until it clicks"], tmp_path / "tok")
    monkeypatch.chdir(tmp_path)
    config = force_config(tokenizer="tok")  # relative: stored resolved
    assert config.tokenizer == str(tmp_path / "tok")
    pre, _ = make_pi0_force_pre_post_processors(config, STATS)
    batch = {
        "observation.force": torch.zeros(1, 6),
        "observation.state": torch.zeros(1, 5),
        "task": ["press the button"],
    }
    tokens = pre(batch)["observation.language.tokens"][0]
    assert tokens[:3].tolist() == [AutoTokenizer.from_pretrained(tmp_path / "tok").convert_tokens_to_ids(w)
                                   for w in ("press", "the", "button")]  # fmt: skip
    pre.save_pretrained(tmp_path / "saved")
    monkeypatch.chdir(os.path.dirname(tmp_path))
    reloaded = PolicyProcessorPipeline.from_pretrained(tmp_path / "saved", config_filename="policy_preprocessor.json")
    assert torch.equal(reloaded(batch)["observation.language.tokens"][0], tokens)


def test_a_tokenizer_larger_than_the_models_vocabulary_is_refused_at_start_up_naming_both_sizes(tmp_path):
    """Before, lerobot-train crashed at step 1 with an IndexError in the embedding."""
    words = [f"w{k}" for k in range(40)]
    size = build_tokenizer([" ".join(words)], tmp_path / "tok")
    with pytest.raises(ConfigError, match=rf"has {size} tokens, more than the model's vocab_size \(32\)"):
        make_pi0_force_pre_post_processors(force_config(tokenizer=str(tmp_path / "tok"), vocab_size=32), STATS)
    make_pi0_force_pre_post_processors(force_config(tokenizer=str(tmp_path / "tok"), vocab_size=size), STATS)


def test_the_bench_builds_its_tokenizer_within_the_plans_vocab_size():
    from force_adapter_bench.commands import tokenizer_argv
    from force_adapter_bench.layout import Layout
    from force_adapter_bench.plan_file import load_plan

    argv = tokenizer_argv(load_plan("paper"), Layout(Path("/o"), Path("/r")))
    assert argv[argv.index("--max-vocab") + 1] == str(load_plan("paper").train.policy["vocab_size"])


def test_a_missing_tokenizer_folder_is_refused_naming_it(tmp_path):
    """Before, transformers said it was not a valid repo id."""
    with pytest.raises(ConfigError, match=f"tokenizer folder '{tmp_path / 'none'}' does not exist"):
        make_pi0_force_pre_post_processors(force_config(tokenizer=str(tmp_path / "none")), STATS)
