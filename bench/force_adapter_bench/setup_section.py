"""The report's set-up section: the model, data and seeds, the policy fields, the DAgger rounds, the stages'
wall time, and the machines and software the cells were made with."""

from __future__ import annotations

from typing import Any

from .plan import Plan
from .stages import StageId

# Every cell from before cells named their versions ran on the LeRobot that every distribution then pinned.
UNRECORDED_LEROBOT = "0.6.1"


def software(cells: dict) -> str:
    """The LeRobot, transformers and torch versions the cells were evaluated with, counted."""
    counts: dict[str, int] = {}
    for cell in cells.values():
        versions = cell.get("versions")
        name = (
            ", ".join(f"{package} {version}" for package, version in versions.items())
            if versions
            else f"lerobot {UNRECORDED_LEROBOT} (not recorded in the cell; the pin of the commits that produced it)"
        )
        counts[name] = counts.get(name, 0) + 1
    return "; ".join(f"{name}: {n} cell{'s' * (n != 1)}" for name, n in sorted(counts.items()))


def machines(cells: dict, unrecorded: dict[str, Any]) -> str:
    """The machine that evaluated the cells, or each one with its count of cells; ``unrecorded`` stands for
    cells written before cells named theirs."""
    counts: dict[str, int] = {}
    for cell in cells.values() or [{}]:
        machine = cell.get("machine") or unrecorded
        name = f"{machine['cpu']}, {machine['cores']} cores, one thread a process; Python {machine['python']}"
        counts[name] = counts.get(name, 0) + 1
    if len(counts) == 1:
        return next(iter(counts))
    return "; ".join(f"{name} ({n} cell{'s' * (n != 1)})" for name, n in sorted(counts.items()))


def setup(plan: Plan, cells: dict, walls: dict[str, float], machine: dict[str, Any]) -> list[str]:
    params = {f: c["parameters"] for (_, f, _), c in cells.items()}
    lines = ["## Set-up", ""]
    lines.append("- Parameters: " + ", ".join(f"{f} {params[f]:,}" for f in plan.fusions if f in params))
    camera = " (the wrist camera along the tool)" if plan.wrist_camera == "tool" else ""
    lines.append(
        f"- Model and data: `{plan.policy_type}`, {plan.image_size} px cameras{camera}, {plan.record.episodes} expert "
        f"episodes a task (seeds from {plan.record.seed}), {plan.train.steps} steps at batch {plan.train.batch_size}; "
        f"{plan.eval.split} seeds {plan.eval.seeds[0]}-{plan.eval.seeds[-1]}{_training_seeds(plan)}; the tokenizer knows the "
        f"instructions of {', '.join(f'`{task}`' for task in plan.vocabulary_tasks)}"
    )
    lines.append("- Policy fields: " + ", ".join(f"`{k}={v}`" for k, v in plan.train.policy.items()))
    for name, variant in plan.variants.items():
        if variant.policy and name in plan.fusions and not variant.dagger_of:
            lines.append(f"- {name}'s own policy fields: " + ", ".join(f"`{k}={v}`" for k, v in variant.policy.items()))
    lines += _dagger_rounds(plan, cells)
    lines += _trained_elsewhere(plan, cells)
    kinds: dict[str, float] = {}
    for name, wall in walls.items():
        kind = StageId.parse(name).kind
        kinds[kind] = kinds.get(kind, 0.0) + wall
    lines.append("- Wall time of the stages (summed over stages run in parallel): "
                 + ", ".join(f"{k} {v / 60:.1f} min" for k, v in kinds.items()))  # fmt: skip
    lines.append("- Machine: " + machines(cells, machine))
    lines.append("- Software of the cells: " + software(cells))
    videos = [(key, c["video"]) for key, c in sorted(cells.items()) if c.get("video")]
    if videos:
        lines += ["", "Rollout videos (the first episode of each cell): " + ", ".join(
            f"[{t}/{f}/{c}]({v})" for (t, f, c), v in videos)]  # fmt: skip
    return [*lines, ""]


def _dagger_rounds(plan: Plan, cells: dict) -> list[str]:
    """A line per DAgger variant: what it trained on, and how its labelled base runs did on those episodes."""
    lines = []
    for name in plan.fusions:
        base = plan.variants[name].dagger_of if name in plan.variants else ""
        if not base:
            continue
        rounds = {(t, c["dagger"]["labelled_run"]): c["dagger"] for (t, f, _), c in cells.items()
                  if plan.policy_of(f) == name and "policy_successes" in c.get("dagger", {})}  # fmt: skip
        done = sum(r["policy_successes"] for r in rounds.values())
        outcome = (
            f"; the labelled runs succeeded in {done} of {sum(r['episodes'] for r in rounds.values())}"
            if rounds
            else ""
        )
        lines.append(
            f"- {name}: {base} trained again (same settings and training seeds) on the recording plus "
            f"{plan.dagger.episodes} episodes of {base}'s own run of the same seed (seeds {plan.dagger.seeds[0]}-"
            f"{plan.dagger.seeds[-1]}), every step labelled with the force-guided expert's action (DAgger){outcome}"
        )
    return lines


def _trained_elsewhere(plan: Plan, cells: dict) -> list[str]:
    """A line per checkpoint variant: where it is, its digest, steps and seed (the plan's training is not its)."""
    lines = []
    for name in plan.fusions:
        cell = next((c for (_, f, _), c in sorted(cells.items()) if f == name and "pretrained" in c), None)
        if plan.pretrained(name) is not None and cell is not None:
            lines.append(f"- {name}: trained already, `{cell['pretrained']}` (`model.safetensors` "
                         f"{cell['checkpoint_sha256'][:12]}..., {cell['train_step']} steps, seed {cell['train_seed']}): "
                         "evaluated, not trained; the plan's recording and training are not its")  # fmt: skip
    return lines


def _training_seeds(plan: Plan) -> str:
    if plan.train.seeds == 1:
        return ""
    return f"; each policy trained with seeds {plan.train.seed}-{plan.train.seed + plan.train.seeds - 1}"
