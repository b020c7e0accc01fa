"""``force-adapter-decode-videos``: a dataset's camera videos decoded once, into a dataset of images.

LeRobot's loader decodes a training sample's frames from the episode's video for every sample it
draws (seeking to a key frame and decoding forward), which for a small dataset at a small image size
costs a large share of a training step on a CPU. This writes a copy whose cameras are stored as
images (PNG, lossless) of exactly the frames that decoding gives, with the same statistics and every
other column unchanged, so LeRobot reads it natively and a sample's tensors are equal to the video
dataset's: a training run on the copy is the run on the original, without the decoding.

    force-adapter-decode-videos --input-root data/press_pump --output-root data/press_pump_decoded

The input is only read; the output is built aside and moved into place only once it reloads and its
frames check.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.io_utils import write_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import DEFAULT_FEATURES

from .split_force import check_roots, converter_parser, scratch_beside

VIDEO_BACKEND = "pyav"  # the decoder the bench trains with; the frames written are what it decodes


def as_image(frame: torch.Tensor) -> np.ndarray:
    """A decoded frame [3, h, w] in [0, 1] (LeRobot divides the video's uint8 values by 255) as the uint8
    [h, w, 3] image it came from."""
    return (frame * 255).round().clamp(0, 255).to(torch.uint8).permute(1, 2, 0).numpy()


def decode_videos(
    input_root: Path, output_root: Path, *, input_repo_id: str | None = None, output_repo_id: str | None = None
) -> LeRobotDataset:
    """Write a copy of the dataset at ``input_root`` with its videos as images to ``output_root`` and return it."""
    input_root, output_root = Path(input_root), Path(output_root)
    check_roots(input_root, output_root)
    source = LeRobotDataset(input_repo_id or f"local/{input_root.name}", root=input_root, video_backend=VIDEO_BACKEND)
    features = source.meta.features
    videos = [key for key, feature in features.items() if feature["dtype"] == "video"]
    if not videos:
        raise ValueError(
            f"dataset {input_root} has no video features (its features: {sorted(features)}); nothing to decode"
        )
    columns = {
        key: ({"dtype": "image", "shape": feature["shape"], "names": feature["names"]} if key in videos else feature)
        for key, feature in features.items() if key not in DEFAULT_FEATURES
    }  # fmt: skip
    repo_id = output_repo_id or f"local/{output_root.name}"
    with scratch_beside(output_root) as workspace:
        copy = LeRobotDataset.create(
            repo_id=repo_id, fps=source.fps, root=workspace / "out", features=columns, use_videos=False,
            robot_type=source.meta.robot_type,
        )  # fmt: skip
        for episode in source.meta.episodes:
            for index in range(episode["dataset_from_index"], episode["dataset_to_index"]):
                item = source[index]
                values = {key: as_image(item[key]) if key in videos else item[key].numpy() for key in columns}
                copy.add_frame({**values, "task": item["task"]})
            copy.save_episode(parallel_encoding=False)
        copy.finalize()
        write_stats(source.meta.stats, workspace / "out")  # the original's: the normalization is unchanged
        result = LeRobotDataset(repo_id, root=workspace / "out")
        check_equal(source, result, sorted({0, len(source) // 2, len(source) - 1}))
        (workspace / "out").rename(output_root)
    return LeRobotDataset(repo_id, root=output_root)


def check_equal(source: LeRobotDataset, copy: LeRobotDataset, indices: list[int]) -> None:
    """Raise unless ``copy`` has ``source``'s frames, episodes and, at ``indices``, equal tensors."""
    if (copy.meta.total_frames, copy.meta.total_episodes) != (source.meta.total_frames, source.meta.total_episodes):
        raise RuntimeError(
            f"the decoded copy has {copy.meta.total_frames} frames in {copy.meta.total_episodes} episodes, the input "
            f"{source.meta.total_frames} in {source.meta.total_episodes}"
        )
    for index in indices:
        original, decoded = source[index], copy[index]
        for key, value in original.items():
            if isinstance(value, torch.Tensor) and not torch.equal(value, decoded[key]):
                raise RuntimeError(f"frame {index}: the decoded copy's {key} differs from the input's")


def main(argv: Sequence[str] | None = None) -> int:
    parser = converter_parser("force-adapter-decode-videos", __doc__)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        result = decode_videos(
            args.input_root, args.output_root, input_repo_id=args.input_repo_id, output_repo_id=args.output_repo_id
        )
    except (OSError, KeyError, ValueError, RuntimeError) as error:
        print(f"force-adapter-decode-videos: error: {error}", file=sys.stderr)
        return 2
    cameras = [key for key, feature in result.meta.features.items() if feature["dtype"] == "image"]
    print(
        f"wrote {result.root}: {result.meta.total_episodes} episodes, {result.meta.total_frames} frames; images {cameras}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
