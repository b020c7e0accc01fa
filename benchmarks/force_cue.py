"""How well one force reading tells press_pump_v1's stop from its stroke, clean and under augmentation.

Rolls the force-guided expert out on validation seeds (no camera is rendered) and keeps the readings of
its pressing steps once the head has moved ``--moved`` mm: labelled "at the stop" when the head is within
``--at-stop`` mm of its stroke's end, else "in the stroke". Prints JSON: how many readings of each, their
median Fz, and the best balanced accuracy of a threshold on Fz (what a policy seeing one reading at a
time could at best do with it), on the clean readings and after `augment_readings` with the press_pump_v1
plan's augmentation (its FVLMoE's) but its force offset set to each ``--offsets`` (N; the torque offset
scaled alike). One thread.

    python benchmarks/force_cue.py [--episodes 20] [--seed 50000] [--offsets 0 0.5 1 1.5]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch
from force_adapter_bench.machine import describe
from force_adapter_bench.plan_file import load_plan
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.experts import make_expert, run_episode

from force_adapter.augmentation import augment_readings
from force_adapter.config import ForceAugmentation

TASK = "press_pump_v1"
RECIPE = load_plan(TASK).adapter_options("fvlmoe_flow4_augmented")["augmentation"]  # the trained policy's
FZ = 2  # the force axes are (Fx, Fy, Fz)


def pressing_readings(seeds: range, moved_mm: float, at_stop_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """The expert's readings [n, 6] while it presses, and whether each is at the stop [n]."""
    env = ForceSimEnv(task=TASK, image_size=8, render_mode=None)
    expert = make_expert(TASK, use_force=True)
    readings, at_stop = [], []

    def keep(observation: dict, action: np.ndarray) -> None:
        depth_mm = env.task.depth(env.data) * 1e3
        if expert.phase == "press" and depth_mm >= moved_mm:
            readings.append(np.asarray(observation["force"], dtype=np.float32))
            at_stop.append(depth_mm >= env.task.stroke * 1e3 - at_stop_mm)

    for seed in seeds:
        run_episode(env, expert, seed, on_step=keep)
    env.close()
    return np.stack(readings), np.array(at_stop)


def best_balanced_accuracy(fz: np.ndarray, at_stop: np.ndarray) -> float:
    """The best mean of the two classes' recalls for the rule "at the stop when Fz > t", over every t."""
    order = np.argsort(fz)
    stop_sorted = at_stop[order]
    # with t between the i-th and (i+1)-th smallest reading: readings above t are called "at the stop"
    stops_below = np.concatenate([[0], np.cumsum(stop_sorted)])
    strokes_below = np.concatenate([[0], np.cumsum(~stop_sorted)])
    stop_recall = 1 - stops_below / stop_sorted.sum()
    stroke_recall = strokes_below / (~stop_sorted).sum()
    return float(np.max((stop_recall + stroke_recall) / 2))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=50000, help="first seed (validation seeds by default)")
    parser.add_argument("--moved", type=float, default=1.0, help="mm the head has moved before a reading counts")
    parser.add_argument("--at-stop", type=float, default=0.5, help="mm from the stroke's end counted as the stop")
    parser.add_argument("--offsets", nargs="+", type=float, default=[0.0, 0.5, 1.0, 1.5], help="N, force_offset")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.moved < 0 or args.at_stop <= 0 or min(args.offsets) < 0:
        parser.error(f"need --episodes >= 1, --moved >= 0, --at-stop > 0 and --offsets >= 0, got {args.episodes}, "
                     f"{args.moved}, {args.at_stop}, {args.offsets}")  # fmt: skip
    torch.set_num_threads(1)
    torch.manual_seed(0)
    readings, at_stop = pressing_readings(range(args.seed, args.seed + args.episodes), args.moved, args.at_stop)
    if at_stop.all() or not at_stop.any():
        raise SystemExit(
            f"force_cue: every kept reading is on one side of the stop ({at_stop.sum()} of {len(at_stop)})"
        )
    batch = torch.from_numpy(readings).unsqueeze(1)  # [n, 1, 6]: one reading a sample
    augmented = {}
    for offset in args.offsets:
        scaled = offset / RECIPE["force_offset"]
        recipe = ForceAugmentation(
            **{**RECIPE, "force_offset": offset, "torque_offset": RECIPE["torque_offset"] * scaled}
        )
        fz = augment_readings(batch, recipe)[:, 0, FZ].numpy()
        augmented[f"{offset:g}"] = round(best_balanced_accuracy(fz, at_stop), 3)
    print(json.dumps({
        "task": TASK, "seeds": [args.seed, args.seed + args.episodes - 1], "moved_mm": args.moved,
        "at_stop_mm": args.at_stop,
        "readings": {"at_stop": int(at_stop.sum()), "in_stroke": int((~at_stop).sum())},
        "median_fz_n": {"at_stop": round(float(np.median(readings[at_stop, FZ])), 2),
                        "in_stroke": round(float(np.median(readings[~at_stop, FZ])), 2)},
        "balanced_accuracy": {"clean": round(best_balanced_accuracy(readings[:, FZ], at_stop), 3),
                              "augmented_by_force_offset_n": augmented},
        "machine": describe(threads=1),
    }, indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
