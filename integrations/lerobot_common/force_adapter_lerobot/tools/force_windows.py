"""``force-adapter-force-windows``: add the force's windows a force history or a future-force head trains on.

LeRobot gives a training sample its neighbours' values only through ``delta_timestamps``, the same for
every observation key (cameras included), so the readings around a frame are written into the
dataset once instead: ``observation.force_history`` [K, 6], the frame's last K readings (its own last;
before an episode's first frame, the first reading repeated) and ``observation.force_future`` [H, 6],
the next H readings (after the last frame, the last reading repeated), for
``--policy.force_adapter.force_history=K`` and ``future_force_coef > 0`` (H: the policy's chunk size).
The windows' statistics are the force's, per axis, at every reading (how the policies' processors
normalize them). The input is only read; the output is a new dataset, built aside and moved into place
only once it reloads and checks.

    force-adapter-force-windows --input-root data/insert_plug --output-root data/insert_plug_w --history 4 --future 20
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from lerobot.datasets.io_utils import write_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from .split_force import FORCE_KEY, check_roots, converter_parser, modify, read_column, scratch_beside

HISTORY_KEY, FUTURE_KEY = f"{FORCE_KEY}_history", f"{FORCE_KEY}_future"


def windows(force: np.ndarray, episodes: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per frame [N, len(offsets), f]: the readings ``offsets`` frames away, clamped to the frame's episode."""
    starts = {e: np.flatnonzero(episodes == e)[[0, -1]] for e in np.unique(episodes)}
    first = np.array([starts[e][0] for e in episodes])
    last = np.array([starts[e][1] for e in episodes])
    rows = np.arange(len(force))[:, None] + offsets[None, :]
    return force[np.clip(rows, first[:, None], last[:, None])]


def window_stats(stats: dict, added: dict) -> dict:
    """The dataset's statistics plus each window's: the force's own, per axis, at every reading (as the
    policies' processors normalize a window, so that a reading is normalized alike wherever it sits)."""
    force = stats[FORCE_KEY]
    tiled = {
        key: {name: np.broadcast_to(value, (info["shape"][0], 6)) if np.shape(value) == (6,) else value
              for name, value in force.items()}
        for key, (_, info) in added.items()
    }  # fmt: skip
    return {**stats, **tiled}


def add_force_windows(
    input_root: Path,
    output_root: Path,
    *,
    history: int = 1,
    future: int = 0,
    input_repo_id: str | None = None,
    output_repo_id: str | None = None,
) -> LeRobotDataset:
    """Write a copy of the dataset at ``input_root`` with the windows to ``output_root`` and return it."""
    input_root, output_root = Path(input_root), Path(output_root)
    check_roots(input_root, output_root)
    if history < 1 or future < 0 or (history == 1 and future == 0):
        raise ValueError(f"ask for a window: --history K > 1 and/or --future H > 0, got {history} and {future}")
    source = LeRobotDataset(input_repo_id or f"local/{input_root.name}", root=input_root)
    features = source.meta.features
    if FORCE_KEY not in features or tuple(features[FORCE_KEY]["shape"]) != (6,):
        raise KeyError(
            f"dataset {input_root} has no 6-value {FORCE_KEY!r} (its features: {sorted(features)}); "
            "a wrench kept in the state is moved there by force-adapter-split-force first"
        )
    clash = sorted({HISTORY_KEY, FUTURE_KEY} & set(features))
    if clash:
        raise ValueError(f"dataset {input_root} already has {clash}; write the windows from the dataset without them")
    force, episodes, frames = read_column(source, FORCE_KEY)
    bad = np.flatnonzero(~np.isfinite(force).all(axis=1))
    if bad.size:  # it would be copied into the windows of the next frames
        where = ", ".join(f"episode {episodes[i]} frame {frames[i]}" for i in bad[:5])
        raise ValueError(f"{input_root}: {FORCE_KEY} is not finite in {bad.size} frames ({where}); nothing was written")
    longest = int(np.bincount(episodes).max())
    for flag, readings in (("--history", history), ("--future", future)):
        if readings > longest:  # every window would be mostly the first or last reading repeated
            raise ValueError(
                f"{flag} {readings} is longer than every episode (the longest has {longest} frames); nothing was written"
            )
    add = {}
    if history > 1:
        add[HISTORY_KEY] = windows(force, episodes, np.arange(1 - history, 1))
    if future:
        add[FUTURE_KEY] = windows(force, episodes, np.arange(1, future + 1))
    add = {key: (values, {"dtype": "float32", "shape": values.shape[1:], "names": None}) for key, values in add.items()}
    repo_id = output_repo_id or f"local/{output_root.name}"
    with scratch_beside(output_root) as workspace:
        copy = modify(source, add, None, workspace / "out", repo_id)
        write_stats(window_stats(copy.meta.stats, add), workspace / "out")
        result = LeRobotDataset(repo_id, root=workspace / "out")
        if (result.meta.total_frames, result.meta.total_episodes) != (len(force), source.meta.total_episodes):
            raise RuntimeError(f"the windowed copy has {result.meta.total_frames} frames, the input {len(force)}")
        for key, (values, info) in add.items():
            if tuple(result[0][key].shape) != info["shape"]:
                raise RuntimeError(f"reloaded frame 0 has {key} of shape {tuple(result[0][key].shape)}")
        (workspace / "out").rename(output_root)
    return LeRobotDataset(repo_id, root=output_root)


def main(argv: Sequence[str] | None = None) -> int:
    parser = converter_parser("force-adapter-force-windows", __doc__)
    parser.add_argument("--history", type=int, default=1, help="K: the last K readings per frame (K > 1 adds them)")
    parser.add_argument("--future", type=int, default=0, help="H: the next H readings per frame (the chunk size)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        result = add_force_windows(
            args.input_root, args.output_root, history=args.history, future=args.future,
            input_repo_id=args.input_repo_id, output_repo_id=args.output_repo_id,
        )  # fmt: skip
    except (OSError, KeyError, ValueError, RuntimeError) as error:
        print(f"force-adapter-force-windows: error: {error}", file=sys.stderr)
        return 2
    added = [key for key in (HISTORY_KEY, FUTURE_KEY) if key in result.meta.features]
    shapes = ", ".join(f"{key} {tuple(result.meta.features[key]['shape'])}" for key in added)
    print(f"wrote {result.root}: {result.meta.total_episodes} episodes, {result.meta.total_frames} frames; {shapes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
