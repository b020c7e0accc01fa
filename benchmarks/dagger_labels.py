"""What a DAgger round's labels tell the policy, as stored and as the current shadowing expert would label.

Each ``seed_<seed>.npz`` of a labels folder (``--env.expert_labels``, the bench's
``<output>/dagger/<task>/<run>/labels``) is replayed in the simulator with the policy's own actions on
its seed (the replay must retrace the stored states, or the script stops), and labelled again. Prints
JSON: episodes, the replay's largest state deviation, and for the stored and the new labels the mean
and std of the vertical label (m a step; the expert's own recording of press_pump: about -0.004), the
in-contact steps (force z above 1 N) labelled upwards, and those of them before the stroke was done
(press_pump: the task's stroke below its success threshold, read on the replay). One thread, no cameras.

    python benchmarks/dagger_labels.py <labels folder> [--variant default]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from force_adapter_bench.machine import describe
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.expert_labels import LABEL_NAME, ShadowExpert
from lerobot_env_forcesim.experts import PressPumpExpert
from lerobot_env_forcesim.tasks.press_pump import STROKE_DONE

REPLAY_TOLERANCE = 1e-3  # m or rad, on the state: beyond it the replay is another episode
CONTACT_N = PressPumpExpert.CONTACT_N  # the force the expert takes for touching


def relabel(env: ForceSimEnv, episode: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """The current expert's labels [T, 6] along the episode's replay, whether each step [T] came before the
    task was done (press_pump: the stroke unfinished; other tasks: every step), and the largest state error."""
    observation, _ = env.reset(seed=int(episode["seed"]))
    shadow = ShadowExpert(env.task.name)
    shadow.reset(env, observation)
    labels, unfinished, deviation = [], [], 0.0
    for state, action in zip(episode["state"], episode["policy_action"], strict=True):
        deviation = max(deviation, float(np.abs(observation["agent_pos"] - state).max()))
        labels.append(shadow.label(env, observation))
        stroke = env.task.pressed if env.task.name == "press_pump" else 0.0
        unfinished.append(stroke < STROKE_DONE)
        observation, *_ = env.step(action)
    return np.stack(labels), np.array(unfinished), deviation


def summary(labels: list[np.ndarray], forces: list[np.ndarray], unfinished: list[np.ndarray]) -> dict:
    vertical = np.concatenate([label[:, 2] for label in labels])
    contact = np.concatenate([force[:, 2] > CONTACT_N for force in forces])
    up = contact & (vertical > 0)
    return {
        "mean_vertical_m": round(float(vertical.mean()), 5),
        "std_vertical_m": round(float(vertical.std()), 5),
        "contact_steps": int(contact.sum()),
        "contact_steps_labelled_up": int(up.sum()),
        "contact_steps_labelled_up_unfinished": int((up & np.concatenate(unfinished)).sum()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("labels", type=Path, help="a folder of seed_<seed>.npz")
    parser.add_argument("--variant", default="default", help="the task variant the episodes ran on")
    args = parser.parse_args()
    torch.set_num_threads(1)
    files = sorted(p for p in args.labels.iterdir() if LABEL_NAME.fullmatch(p.name)) if args.labels.is_dir() else []
    if not files:
        parser.error(f"labels: no seed_<seed>.npz in {str(args.labels)!r}")
    episodes = [dict(np.load(path)) for path in files]
    tasks = {str(episode["task"]) for episode in episodes}
    if len(tasks) != 1:
        parser.error(f"labels: episodes of one task expected, got {sorted(tasks)}")
    env = ForceSimEnv(tasks.pop(), variant=args.variant, cameras=())
    try:
        new, unfinished, worst = [], [], 0.0
        for path, episode in zip(files, episodes, strict=True):
            labels, before_done, deviation = relabel(env, episode)
            if deviation > REPLAY_TOLERANCE:
                raise SystemExit(
                    f"{path}: the replay left the stored states by {deviation:.4f} (tolerance {REPLAY_TOLERANCE}); "
                    f"the episodes ran on other settings than --variant {args.variant!r}"
                )
            new.append(labels)
            unfinished.append(before_done)
            worst = max(worst, deviation)
    finally:
        env.close()
    forces = [episode["force"] for episode in episodes]
    result = {
        "labels": str(args.labels),
        "task": env.task.name,
        "episodes": len(episodes),
        "successes": sum(bool(episode["success"]) for episode in episodes),
        "replay_max_state_deviation": worst,
        "stored": summary([episode["action"] for episode in episodes], forces, unfinished),
        "current_expert": summary(new, forces, unfinished),
        "machine": describe(threads=1),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
