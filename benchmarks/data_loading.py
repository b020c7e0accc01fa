"""Where a training step's time goes at the benchmark's size: loading a batch from the video dataset, from
its decoded copy (`force-adapter-decode-videos`), and the model's update.

    python benchmarks/data_loading.py                      # press_pump, 20 recorded episodes, 64 px, batch 16
    python benchmarks/data_loading.py --episodes 50 --batches 50 --workers 0 2

It records the expert's episodes with the simulator (as the benchmark's record stage does, videos
decoded with pyav as its training does), decodes a copy, and times batches of ``--batch-size``
shuffled samples with a chunk of ``chunk_size`` future actions each (what ``lerobot-train`` loads)
through torch's ``DataLoader`` for each dataset and each ``--workers`` count, after one warm-up batch.
The update is `flow_samples.py`'s training step of the same plan's policy. Prints one JSON document
naming the machine, the threads and the sizes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch
from flow_samples import make_batch, make_policy, step_seconds  # this folder's script: the plan's policy
from force_adapter_bench.machine import cpu_model, stack_versions
from force_adapter_bench.plan_file import load_plan
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot_env_forcesim.record import record

from force_adapter_lerobot.tools.decode_videos import VIDEO_BACKEND, decode_videos


def batch_seconds(dataset: LeRobotDataset, batch_size: int, batches: int, workers: int) -> float:
    """The median seconds to load one shuffled batch (after a warm-up batch)."""
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=batch_size, shuffle=True, num_workers=workers, generator=torch.Generator().manual_seed(0)
    )
    times, start = [], time.perf_counter()
    for count, _ in enumerate(loader):
        now = time.perf_counter()
        times.append(now - start)
        start = now
        if count == batches:
            break
    return statistics.median(times[1:])


def folder_mb(root: Path) -> float:
    return round(sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 1e6, 2)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--plan", default="paper", help="the benchmark plan whose image size, batch and policy are used"
    )
    parser.add_argument("--task", default="press_pump")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--batches", type=int, default=30, help="timed batches per loader, after a warm-up")
    parser.add_argument("--workers", type=int, nargs="+", default=[0], help="DataLoader worker counts")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    plan = load_plan(args.plan)
    chunk = plan.train.policy.get("chunk_size", 50)
    with tempfile.TemporaryDirectory() as scratch:
        video_root, decoded_root = Path(scratch) / args.task, Path(scratch) / f"{args.task}_decoded"
        repo_id = f"local/forcesim_{args.task}"
        source, _ = record(args.task, args.episodes, video_root, image_size=plan.image_size, repo_id=repo_id,
                           progress=False)  # fmt: skip
        start = time.perf_counter()
        decode_videos(video_root, decoded_root, input_repo_id=repo_id)
        decode_s = time.perf_counter() - start
        actions = {"action": [i / source.fps for i in range(chunk)]}
        datasets = {
            "video": LeRobotDataset(repo_id, root=video_root, delta_timestamps=actions, video_backend=VIDEO_BACKEND),
            "decoded": LeRobotDataset("local/decoded", root=decoded_root, delta_timestamps=actions),
        }
        loading = {
            f"{name}_workers_{workers}": round(batch_seconds(dataset, plan.train.batch_size, args.batches, workers), 4)
            for name, dataset in datasets.items() for workers in args.workers
        }  # fmt: skip
        sizes = {"video_mb": folder_mb(video_root), "decoded_mb": folder_mb(decoded_root)}
        frames = source.meta.total_frames
    policy = make_policy(plan, 1)
    update = statistics.median(step_seconds(policy, make_batch(policy, plan.train.batch_size), 5))
    print(json.dumps({
        "benchmark": "data_loading", "plan": plan.name, "task": args.task, "episodes": args.episodes, "frames": frames,
        "image_size": plan.image_size, "batch_size": plan.train.batch_size, "action_chunk": chunk,
        "threads": args.threads, "machine": cpu_model(), "software": stack_versions(),
        "decode_s": round(decode_s, 1), **sizes, "batch_load_s": loading, "update_s": round(update, 4),
        "load_share_of_step": {name: round(s / (s + update), 3) for name, s in loading.items()},
    }, indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
