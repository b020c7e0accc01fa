"""``force-adapter-decode-videos``: a recorded video dataset's frames as images, every sample's tensors equal."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot_env_forcesim.record import record

from force_adapter_lerobot.tools.decode_videos import decode_videos

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("recorded") / "press_pump"
    record("press_pump", 2, root, seed=5, image_size=32, progress=False)
    return root


def test_every_sample_of_the_decoded_copy_equals_the_video_datasets(recorded, tmp_path):
    done = subprocess.run(
        [str(BIN / "force-adapter-decode-videos"), "--input-root", str(recorded), "--input-repo-id",
         "local/forcesim_press_pump", "--output-root", str(tmp_path / "decoded")],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    source = LeRobotDataset("local/forcesim_press_pump", root=recorded, video_backend="pyav")
    copy = LeRobotDataset("local/decoded", root=tmp_path / "decoded")
    assert {k: f["dtype"] for k, f in copy.meta.features.items() if k.startswith("observation.images")} == {
        "observation.images.front": "image", "observation.images.wrist": "image"}  # fmt: skip
    assert (copy.meta.total_frames, copy.meta.total_episodes) == (source.meta.total_frames, 2)
    for index in range(len(source)):
        original, decoded = source[index], copy[index]
        assert original.keys() <= decoded.keys()
        for key, value in original.items():
            assert torch.equal(value, decoded[key]) if isinstance(value, torch.Tensor) else value == decoded[key], key
    for key, stats in source.meta.stats.items():  # the normalization is the original's
        for name, value in stats.items():
            np.testing.assert_array_equal(np.asarray(copy.meta.stats[key][name]), np.asarray(value), err_msg=key)


def test_a_dataset_without_videos_or_an_existing_output_is_refused(recorded, tmp_path):
    decoded = decode_videos(recorded, tmp_path / "images", input_repo_id="local/forcesim_press_pump")
    with pytest.raises(ValueError, match="has no video features .* nothing to decode"):
        decode_videos(decoded.root, tmp_path / "again")
    with pytest.raises(FileExistsError, match="already exists"):
        decode_videos(recorded, tmp_path / "images", input_repo_id="local/forcesim_press_pump")
    assert not (tmp_path / "again").exists()
