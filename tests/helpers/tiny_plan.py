"""The tiny plan the end-to-end tests run through the real CLIs: seconds a stage, on 32 px images."""

import shutil
from pathlib import Path

TINY = """
name = "tiny"
tasks = ["press_pump"]
fusions = ["none", "fvlmoe"]
image_size = 32
[record]
episodes = 2
[train]
steps = 4
batch_size = 2
save_freq = 2
log_freq = 1
[train.policy]
vlm_width = 32
vlm_mlp_dim = 32
expert_width = 16
expert_mlp_dim = 32
depth = 1
head_dim = 4
vision_width = 16
vision_depth = 1
vision_mlp_dim = 16
vision_heads = 2
vision_patch_size = 8
image_resolution = [32, 32]
vocab_size = 32
chunk_size = 4
n_action_steps = 4
max_state_dim = 8
max_action_dim = 6
tokenizer_max_length = 12
num_inference_steps = 2
[eval]
episodes = 2
batch_size = 2
"""


# The tiny run's recording and tokenizer, with their markers: what a plan on the same data need not run again.
RECORDED = ("data/press_pump", "data/press_pump_force_traces.npy", "tokenizer", "stages/record__press_pump.json",
            "stages/tokenizer.json")  # fmt: skip


def copy_finished(source: Path, target: Path, paths) -> None:
    """Copy a run's finished outputs (files or folders, relative to its output folder) into another's."""
    for path in paths:
        (target / path).parent.mkdir(parents=True, exist_ok=True)
        copy = shutil.copytree if (source / path).is_dir() else shutil.copy2
        copy(source / path, target / path)
