"""The trained policies in `policies/`: they load on any machine as `lerobot-eval` loads them, and a damaged
copy is refused by the strict loader, naming the file."""

import json
import shutil
from pathlib import Path

import pytest
from force_adapter_bench.rollouts import loaded

POLICIES = Path(__file__).parents[2] / "policies" / "press_pump"


def copy_without_its_training_folders(name: str, target: Path) -> Path:
    """A copy of a shipped policy whose configs name a tokenizer folder that exists nowhere (as on a user's machine)."""
    folder = shutil.copytree(POLICIES / name, target / name)
    for config in ("config.json", "train_config.json"):
        text = (folder / config).read_text()
        assert "/work/shipped/out/tokenizer" in text  # what the training machine wrote
        (folder / config).write_text(text.replace("/work/shipped/out/tokenizer", str(target / "no-such-tokenizer")))
    return folder


def test_a_shipped_policy_loads_and_acts_from_its_own_folder_alone(tmp_path):
    folder = copy_without_its_training_folders("fvlmoe_flow4_augmented", tmp_path)
    with loaded(folder, "press_pump") as roller:
        assert roller.policy.config.force_adapter.fusion == "fvlmoe"
        episode = roller.run(0, keep=True)  # a recording seed: no evaluation scene is consulted
    assert 0 < episode.length <= 200 and episode.frames.shape[1:] == (64, 64, 3) and episode.force.shape[1] == 6
    assert json.loads((folder / "force_adapter.json").read_text())["fusion"] == "fvlmoe"


def test_a_damaged_shipped_policy_is_refused_naming_its_file(tmp_path):
    folder = copy_without_its_training_folders("none_flow4", tmp_path)
    weights = folder / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[: 1 << 20])  # a copy cut off
    with pytest.raises(ValueError, match=rf"{weights} is not a whole safetensors file"), loaded(folder, "press_pump"):
        pass
