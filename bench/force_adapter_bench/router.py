"""Router analysis (ForceVLA's appendix): which expert FVLMoE picks over a task's progress.

For a trained ``fvlmoe`` policy and a task, the policy is rolled out with LeRobot's own evaluation
loop (`lerobot.scripts.lerobot_eval.rollout`) and every FVLMoE call's top-1 routing is kept. Each
control step gets the routing of the chunk it executes; steps are placed in ``bins`` bins of
normalized progress (step / episode length) and, per bin and expert, averaged over its steps and
then over the episodes that reach it:

- ``top1_prob_<e>``: the mean over guidance tokens of the router probability of expert ``e`` where
  ``e`` is the token's top-1 expert (0 elsewhere); they add up to the mean top-1 probability;
- ``top1_share_<e>``: the fraction of guidance tokens whose top-1 expert is ``e`` (they add up to 1).

    force-adapter-bench router <checkpoint> --task insert_plug --episodes 20 --output router/
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from force_adapter.fusions import FUSIONS

from .rollouts import loaded


@dataclass(frozen=True)
class Routing:
    """One FVLMoE call: the control step it was made at, each guidance token's top-1 expert and probability."""

    step: int
    expert: np.ndarray  # [t] int
    prob: np.ndarray  # [t] float


@dataclass(frozen=True)
class Episode:
    seed: int
    length: int  # control steps
    success: bool
    routings: list[Routing]  # in step order; the first at step 0


def profile(episodes: list[Episode], num_experts: int, bins: int = 100) -> dict[str, np.ndarray]:
    """``top1_prob`` and ``top1_share`` [bins, e] and ``episodes`` [bins] (how many reach each bin)."""
    prob_sum, share_sum = np.zeros((bins, num_experts)), np.zeros((bins, num_experts))
    reached = np.zeros(bins, int)
    for episode in episodes:
        if not episode.routings or episode.routings[0].step != 0:
            raise ValueError(f"episode of seed {episode.seed} has no routing for its first step")
        starts = [r.step for r in episode.routings]
        per_step_prob = np.zeros((episode.length, num_experts))
        per_step_share = np.zeros((episode.length, num_experts))
        for step in range(episode.length):
            routing = episode.routings[np.searchsorted(starts, step, side="right") - 1]
            one_hot = np.eye(num_experts)[routing.expert]  # [t, e]
            per_step_prob[step] = (one_hot * routing.prob[:, None]).mean(0)
            per_step_share[step] = one_hot.mean(0)
        index = np.minimum((np.arange(episode.length) * bins) // episode.length, bins - 1)
        for b in np.unique(index):
            prob_sum[b] += per_step_prob[index == b].mean(0)
            share_sum[b] += per_step_share[index == b].mean(0)
            reached[b] += 1
    with np.errstate(invalid="ignore"):
        return {
            "top1_prob": prob_sum / reached[:, None],
            "top1_share": share_sum / reached[:, None],
            "episodes": reached,
        }


def write_profile(result: dict[str, np.ndarray], folder: Path, task: str, summary: dict) -> list[Path]:
    """``router_<task>.csv``, ``router_<task>.png`` and ``router_<task>.json`` (the rollouts' summary)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    bins, experts = result["top1_prob"].shape
    csv_path, png_path, json_path = (folder / f"router_{task}.{ext}" for ext in ("csv", "png", "json"))
    with csv_path.open("w", newline="") as out:
        writer = csv.writer(out)
        columns = [*(f"top1_prob_{e}" for e in range(experts)), *(f"top1_share_{e}" for e in range(experts))]
        writer.writerow(["bin", "progress_start", "progress_end", "episodes", *columns])
        for b in range(bins):
            values = [*result["top1_prob"][b], *result["top1_share"][b]]
            writer.writerow([b, b / bins, (b + 1) / bins, int(result["episodes"][b]), *(f"{v:.6f}" for v in values)])
    progress = (np.arange(bins) + 0.5) / bins
    figure, axes = plt.subplots(figsize=(7, 3.5))
    for e in range(experts):
        axes.plot(progress, result["top1_prob"][:, e], label=f"expert {e}")
    axes.set(xlabel="task progress (step / episode length)", ylabel="mean top-1 probability", xlim=(0, 1),
             title=f"FVLMoE routing over {task} ({summary['episodes']} episodes)")  # fmt: skip
    axes.legend(loc="upper right", fontsize="small")
    figure.tight_layout()
    figure.savefig(png_path, dpi=120)
    plt.close(figure)
    json_path.write_text(json.dumps(summary, indent=2))
    return [csv_path, png_path, json_path]


def collect(
    checkpoint: Path, task: str, episodes: int, seed: int, device: str = "cpu", wrist_camera: str = "legacy"
) -> list[Episode]:
    """Roll the policy out ``episodes`` times on ``task`` (seeds ``seed, seed + 1, ...``), as ``lerobot-eval``,
    with the wrist camera it was trained with (``wrist_camera``, the plan's)."""
    adapter = json.loads((checkpoint / "config.json").read_text()).get("force_adapter", {})
    if not FUSIONS.get(adapter.get("fusion"), FUSIONS["none"]).has_fvlmoe:
        raise ValueError(f"{checkpoint} is not an fvlmoe policy (fusion: {adapter.get('fusion')}); "
                         "only FVLMoE has a router")  # fmt: skip
    results = []
    with loaded(checkpoint, task, device, wrist_camera) as roller:
        for k in range(episodes):
            recorder = _RoutingRecorder()
            episode = roller.run(seed + k, on_action=recorder)
            results.append(Episode(episode.seed, episode.length, episode.success, recorder.routings))
    return results


class _RoutingRecorder:
    """Called after every ``select_action``: keeps each new FVLMoE call's top-1 routing with its step."""

    def __init__(self) -> None:
        self.routings: list[Routing] = []
        self._step, self._last = 0, None

    def __call__(self, policy) -> None:
        out = policy.adapter_output()
        if out is not self._last:  # a new action chunk: FVLMoE ran again
            router = out.router
            self.routings.append(Routing(self._step, router.expert_index[:, 0].cpu().numpy(),
                                         router.expert_prob[:, 0].cpu().numpy()))  # fmt: skip
            self._last = out
        self._step += 1
