"""Expert labels for the states a policy visits (DAgger-style data): the task's scripted expert shadows an
env that a policy drives, and each step keeps the observation the policy acted on beside the action the
expert would have taken there.

``lerobot-eval ... --env.expert_labels=<folder>`` writes one ``seed_<seed>.npz`` per finished episode;
``forcesim-labelled-dataset`` turns such a folder into a LeRobotDataset with ``forcesim-record``'s
features, which LeRobot's ``lerobot-edit-dataset --operation.type merge`` merges with the expert's own
recording for the next training.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .experts import make_expert
from .record import MIN_VIDEO_SIZE, dataset_features, remove_empty_folders

if TYPE_CHECKING:
    from .env import ForceSimEnv

LABEL_FILE = "seed_{seed}.npz"
LABEL_NAME = re.compile(r"seed_(\d+)\.npz")


class ShadowExpert:
    """The task's expert, its setpoint kept at the env's: a label is the delta the expert would command from
    where the env's setpoint is now, whoever moved it there. Its phases follow the observations (the tool
    above the target, the force, the motion) and, where the expert has a `follow` rule (press_pump), the
    state the policy brought: on the head it presses, however it got there. On the expert's own episode
    the labels are its actions (tested)."""

    def __init__(self, task: str, use_force: bool = True) -> None:
        self.expert = make_expert(task, use_force)

    def reset(self, env: ForceSimEnv, observation: dict) -> None:
        self.expert.reset(env, observation)

    def label(self, env: ForceSimEnv, observation: dict) -> np.ndarray:
        """The expert's action [6] for ``observation``, the state ``env`` is in now."""
        self.expert.setpoint = env.target_pos.copy()
        self.expert.follow(np.asarray(observation["agent_pos"][:3], np.float64), np.asarray(observation["force"]))
        return self.expert.act(observation)


@dataclass
class EpisodeLabels:
    """One episode's labelled steps, written to ``folder`` once it ends (seeded episodes only: an episode a
    vector env reset itself, without a seed, cannot be told apart from others)."""

    folder: Path
    task: str
    shadow: ShadowExpert
    seed: int | None = None
    steps: list[dict] = field(default_factory=list)

    def start(self, env: ForceSimEnv, observation: dict, seed: int | None) -> None:
        self.shadow.reset(env, observation)
        self.seed, self.steps = seed, []

    def keep(self, env: ForceSimEnv, observation: dict, action: np.ndarray) -> None:
        """The step the policy takes from ``observation`` with ``action``, before the env applies it."""
        label = self.shadow.label(env, observation)
        self.steps.append(
            {"observation": observation, "action": label, "policy_action": np.asarray(action, np.float32)}
        )

    def write(self, env: ForceSimEnv, success: bool) -> Path | None:
        """``seed_<seed>.npz`` (written whole, then renamed into place); None when there is nothing to write."""
        if self.seed is None or not self.steps:
            return None
        observations = [step["observation"] for step in self.steps]
        arrays = {
            **{
                f"images.{camera}": np.stack([o["pixels"][camera] for o in observations])
                for camera in observations[0]["pixels"]
            },
            "state": np.stack([o["agent_pos"] for o in observations]),
            "force": np.stack([o["force"] for o in observations]),
            "action": np.stack([step["action"] for step in self.steps]),
            "policy_action": np.stack([step["policy_action"] for step in self.steps]),
        }
        path = self.folder / LABEL_FILE.format(seed=self.seed)
        if path.exists():
            raise FileExistsError(
                f"{path} exists: label each seed once (a new --env.expert_labels folder, or other seeds)"
            )
        partial = self.folder / f".{path.name}.partial"
        with open(partial, "wb") as file:
            np.savez_compressed(file, **arrays, seed=self.seed, task=self.task, fps=env.control_hz, success=success)
        os.replace(partial, path)
        self.steps = []
        return path


def labelled_dataset(labels: Path, root: Path, *, repo_id: str | None = None, use_videos: bool = True):
    """A LeRobotDataset at ``root`` (new) of the labelled episodes in ``labels``, by seed: each step's
    observation with the expert's action, the instruction of the task; ``forcesim-record``'s features."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from .tasks import TASKS

    named = {int(m[1]): path for path in Path(labels).glob("*.npz") if (m := LABEL_NAME.fullmatch(path.name))}
    files = [named[seed] for seed in sorted(named)]
    if not files:
        raise ValueError(f"--labels {labels} holds no {LABEL_FILE.format(seed='<seed>')} files")
    root = Path(root)
    if root.exists():
        raise FileExistsError(f"--root {root} already exists; choose a new folder")
    headers = [(str((e := np.load(path))["task"]), int(e["fps"]), e["images.front"].shape[1]) for path in files]
    task, fps, size = headers[0]
    for path, header in zip(files, headers, strict=True):
        if header != headers[0]:
            raise ValueError(
                f"{path}: task {header[0]!r}, {header[1]} fps, {header[2]} px frames, but {files[0].name} has "
                f"{task!r}, {fps} fps, {size} px: one dataset holds one task at one rate and size"
            )
    if use_videos and size < MIN_VIDEO_SIZE:
        raise ValueError(f"{files[0]}: frames of {size} px are too small for the video encoder (>= {MIN_VIDEO_SIZE})")
    dataset = LeRobotDataset.create(
        repo_id=repo_id or f"local/forcesim_{task}_labelled", fps=fps, root=root,
        features=dataset_features(size, use_videos), use_videos=use_videos, robot_type="panda",
    )  # fmt: skip
    try:
        for path in files:
            with np.load(path) as stored:  # each array read once (an .npz decompresses it on every access)
                episode = {key: stored[key] for key in ("images.front", "images.wrist", "state", "force", "action")}
            for t in range(len(episode["action"])):
                dataset.add_frame({
                    **{f"observation.images.{c}": episode[f"images.{c}"][t] for c in ("front", "wrist")},
                    "observation.state": episode["state"][t],
                    "observation.force": episode["force"][t],
                    "action": episode["action"][t],
                    "task": TASKS[task].instruction,
                })  # fmt: skip
            dataset.save_episode(parallel_encoding=False)
    finally:
        dataset.finalize()
        remove_empty_folders(root)
    return dataset


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="forcesim-labelled-dataset", description=__doc__.split("\n\n")[0])
    parser.add_argument("--labels", type=Path, required=True, help="folder of seed_<seed>.npz (--env.expert_labels)")
    parser.add_argument("--root", type=Path, required=True, help="new dataset folder (must not exist)")
    parser.add_argument("--repo-id")
    parser.add_argument("--images", action="store_true",
                        help="cameras as images, not videos: the features of a decoded recording (force-adapter-decode-videos)")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        dataset = labelled_dataset(args.labels, args.root, repo_id=args.repo_id, use_videos=not args.images)
    except (OSError, ValueError) as error:
        print(f"forcesim-labelled-dataset: error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {dataset.root}: {dataset.meta.total_episodes} episodes, {dataset.meta.total_frames} frames")
    return 0


if __name__ == "__main__":
    sys.exit(main())
