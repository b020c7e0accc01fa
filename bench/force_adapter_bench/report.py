"""The report: markdown tables in the shape of ForceVLA's, PNG plots (`plots`), and one JSON of every cell.

Tables: success per task and fusion with the average (the paper's Table 1), force sensitivity
(each force-reading policy with its force zeroed and replaced by another episode's), the force
and task measures of every nominal cell, and generalization to the variants and a noisier sensor
(the paper's Table 3). Each rate carries its Wilson 95% interval; the comparisons of two policies
carry their tests (`comparisons`).
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path
from typing import Any

from force_adapter.fusions import FUSIONS

from . import curves, robustness
from .cells import rate
from .comparisons import render as render_comparisons
from .conditions import FORCE_REPLAY, FORCE_ZERO, NOMINAL, Condition
from .machine import describe
from .plan import VALIDATION, Plan
from .plots import plot
from .pooling import pool_runs, render_seeds
from .stages import StageId
from .stats import intervals_overlap, wilson_interval

VARIANT_NAMES = {"fvlmoe_history": "FVLMoE + force history", "fvlmoe_future_force": "FVLMoE + future-force prediction"}
BASE_NAMES = {"pi0_force": "pi0", "pi05_force": "pi05", "smolvla_force": "SmolVLA"}


def policy_name(plan: Plan, fusion: str) -> str:
    """A compared policy's row label, naming the plan's base policy (pi0, pi05, SmolVLA)."""
    base = BASE_NAMES.get(plan.policy_type, plan.policy_type)
    if fusion in FUSIONS:
        return FUSIONS[fusion].label.format(base=base)
    return VARIANT_NAMES.get(fusion, fusion)


MEASURES = {
    "insertion_depth_mm": "insertion depth (mm)", "max_stroke_fraction": "stroke fraction",
    "wiped_fraction": "wiped fraction", "in_band_fraction": "in-band fraction",
}  # fmt: skip


def load_cells(results: Path) -> dict[tuple[str, str, str], dict[str, Any]]:
    """(task, fusion, condition) -> the cell's result file (``cells/<task>__<run>__<condition>.json``)."""
    return _load_results(results / "cells", ("task", "fusion", "condition"))


REFERENCE_NAMES = {"expert": "the scripted expert (reference)", "blind_expert": "the same expert ignoring its sensor"}


def load_references(results: Path) -> dict[tuple[str, str, str], dict[str, Any]]:
    """(task, expert, "nominal") -> the scripted expert's result on the evaluation seeds."""
    found = _load_results(results / "references", ("task", "expert"))
    return {(*key, "nominal"): result for key, result in found.items()}


def _load_results(folder: Path, fields: tuple[str, ...]) -> dict[tuple[str, ...], dict[str, Any]]:
    """The result files of ``folder`` by the identity their names give (``<field>__<field>....json``, as the
    pipeline writes them), each checked against the identity it holds: a copy or a renamed file would
    otherwise replace a real result without a word. Anything else there is refused, naming the file."""
    found = {}
    for path in sorted(folder.glob("*.json")):
        key = tuple(path.stem.split("__"))
        if len(key) != len(fields) or not all(part.isidentifier() for part in key):
            raise ValueError(f"{path} is not a result file of the bench: its name must be "
                             f"{'__'.join(f'<{f}>' for f in fields)}.json; move it out of {folder}")  # fmt: skip
        try:
            result = json.loads(path.read_text())
            held = tuple(result[field] for field in fields)
        except (ValueError, KeyError, TypeError) as error:  # JSONDecodeError is a ValueError
            raise ValueError(f"{path} is not a result file of the bench ({type(error).__name__}: {error})") from None
        if "condition" not in fields and result.get("condition") != "nominal":
            raise ValueError(f"{path} holds condition {result.get('condition')!r}; a reference is nominal")
        if held != key:
            raise ValueError(f"{path} holds the result of {'/'.join(map(str, held))}, not the {'/'.join(key)} its "
                             "name says: a copy or a renamed file; move it out of the folder")  # fmt: skip
        found[key] = result
    return found


def sensitivity_verdict(nominal: dict, zero: dict | None, replay: dict | None) -> str:
    """Whether a policy uses the force: success must drop when its force reading is taken away."""
    perturbed = [c for c in (zero, replay) if c is not None]
    if not perturbed:
        return "not measured"
    if nominal["successes"] == 0:
        return "not measurable: the policy does not succeed with the force either"
    worst = min(perturbed, key=lambda c: c["success_rate"])
    if all(c["success_rate"] >= nominal["success_rate"] for c in perturbed):
        return "**not using force**: success does not drop without it"
    if not intervals_overlap(tuple(worst["wilson95"]), tuple(nominal["wilson95"])):
        return "uses force"
    drop = 100 * (nominal["success_rate"] - worst["success_rate"])
    return f"inconclusive: success drops by {drop:.0f} points, within the intervals"


def training_of(cell: dict) -> str | float:
    """Which training a cell evaluated: its last checkpoint's digest (``training_sha256``; a learning curve's
    cell evaluated an earlier checkpoint of it), the evaluated checkpoint's for cells written before that
    field, or, for cells written before digests were kept, the training's wall time (all of one training's
    cells read it from its one marker)."""
    return cell.get("training_sha256") or cell.get("checkpoint_sha256") or cell["train_wall_s"]


def render_markdown(
    plan: Plan, cells: dict, walls: dict[str, float], machine: dict[str, Any], references: dict | None = None
) -> str:
    lines = [f"# force-adapter-bench: plan `{plan.name}`", ""]
    finished, total = sum(cell in cells for cell in plan.cells()), len(plan.cells())
    if finished < total:
        lines += [f"**Partial**: {finished} of {total} cells evaluated so far.", ""]
    references, runs, cells = references or {}, cells, pool_runs(plan, cells)
    lines += _main_table(plan, cells, references) + _ordering(plan, cells) + render_seeds(plan, runs)
    lines += render_comparisons(plan, cells, references)
    lines += _sensitivity(plan, cells)
    lines += (
        _measures(plan, cells)
        + _generalization(plan, cells)
        + robustness.render(plan, cells)
        + curves.render(plan, cells)
    )
    lines += _action_steps(plan, cells)
    lines += _setup(plan, runs, walls, machine)
    return "\n".join(lines) + "\n"


def _average(row: list[dict | None]) -> str:
    """The pooled rate of a row of cells with its interval, once every cell is there."""
    if any(c is None for c in row):
        return "-"
    k, n = sum(c["successes"] for c in row), sum(c["episodes"] for c in row)
    low, high = wilson_interval(k, n)
    return f"{100 * k / n:.1f}% [{100 * low:.0f}-{100 * high:.0f}]"


def _main_table(plan: Plan, cells: dict, references: dict) -> list[str]:
    """Success per task and policy with the average, the scripted experts' on the same seeds; then the
    published rates, if the plan has some."""
    published = plan.published.success if plan.published else {}
    reported = [t for t in plan.tasks if t in published]
    head = ["policy", *(f"`{t}`" for t in plan.tasks), "average", *(f"published: `{t}`" for t in reported)]
    runs = f" for each of {plan.train.seeds} training seeds, pooled" if plan.train.seeds > 1 else " a cell"
    lines = [f"## Success rate, default variant ({plan.eval.episodes} {_episodes(plan)}{runs}, Wilson 95% interval)",
             ""]  # fmt: skip
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for fusion in plan.fusions:
        row = [cells.get((t, fusion, NOMINAL)) for t in plan.tasks]
        average = _average(row)
        theirs = [f"{100 * published[t][fusion]:.0f}%" if fusion in published[t] else "-" for t in reported]
        lines.append(f"| {policy_name(plan, fusion)} | " + " | ".join([*map(rate, row), average, *theirs]) + " |")
    for expert, name in REFERENCE_NAMES.items():
        row = [references.get((t, expert, NOMINAL)) for t in plan.tasks]
        if any(row):
            lines.append(f"| {name} | " + " | ".join([*map(rate, row), _average(row), *("" for _ in reported)]) + " |")
    if reported:
        lines += ["", (f"Published: {plan.published.source}. Its set-up is not this benchmark's: compare the "
                       "ordering of the policies, not the rates.")]  # fmt: skip
    return [*lines, ""]


def _episodes(plan: Plan) -> str:
    """What a cell's episodes are: evaluation episodes, or validation episodes (where a recipe is chosen)."""
    return "validation episodes" if plan.eval.split == VALIDATION else "episodes"


def _headline_pair(plan: Plan) -> tuple[str, str] | None:
    """The (method, baseline) the claim is about: the plan's first primary comparison, else its FVLMoE
    policy against its policy without force."""
    if plan.primary:
        return plan.primary[0]
    method = next((f for f in plan.fusions if plan.has_fvlmoe(f)), None)
    baseline = next((f for f in plan.fusions if not plan.reads_force(f)), None)
    return None if method is None or baseline is None else (method, baseline)


def _ordering(plan: Plan, cells: dict) -> list[str]:
    """Per task: the policies ranked by success, and whether the headline pair's intervals separate."""
    pair = _headline_pair(plan)
    if pair is None:
        return []
    method, baseline = pair
    lines = ["## The claim, per task", ""]
    for task in plan.tasks:
        c = {f: cells.get((task, f, NOMINAL)) for f in plan.fusions}
        if any(v is None for v in c.values()):
            lines.append(f"- `{task}`: not finished")
            continue
        order = sorted(plan.fusions, key=lambda f: -c[f]["success_rate"])
        separated = not intervals_overlap(tuple(c[method]["wilson95"]), tuple(c[baseline]["wilson95"]))
        ranking = f"{order[0]} ({100 * c[order[0]]['success_rate']:.0f}%)"
        for better, fusion in pairwise(order):
            tie = c[better]["successes"] == c[fusion]["successes"] and c[better]["episodes"] == c[fusion]["episodes"]
            ranking += f" {'=' if tie else '>'} {fusion} ({100 * c[fusion]['success_rate']:.0f}%)"
        overlap = "do not overlap" if separated else "overlap"
        lines.append(f"- `{task}`: {ranking}; {method} and {baseline} intervals {overlap}")
    return [*lines, ""]


def _sensitivity(plan: Plan, cells: dict) -> list[str]:
    rows, retrained = [], False
    for task in plan.tasks:
        for fusion in (f for f in plan.fusions if FORCE_ZERO in plan.conditions(task, f)):
            nominal = cells.get((task, fusion, NOMINAL))
            if nominal is None:
                continue
            zero, replay = cells.get((task, fusion, FORCE_ZERO)), cells.get((task, fusion, FORCE_REPLAY))
            verdict = sensitivity_verdict(nominal, zero, replay)
            if any(c is not None and training_of(c) != training_of(nominal) for c in (zero, replay)):
                verdict += " (retrained*)"
                retrained = True
            rows.append(f"| `{task}` | {fusion} | {rate(nominal)} | {rate(zero)} | {rate(replay)} | {verdict} |")
    if not rows:
        return []
    footnote = [
        "", ("*Retrained: the zeroed or replayed cells evaluated another training of the same plan and seed (the "
             "nominal cell's checkpoint was gone when they ran, as on a fresh machine), so they compare with the "
             "nominal cell only as far as training reproduces."),
    ] if retrained else []  # fmt: skip
    return [
        "## Force sensitivity: the same evaluation with the force reading zeroed, or replaced by another episode's",
        "", "| task | policy | force | zeroed | another episode's | verdict |", "|---|---|---|---|---|---|",
        *rows, *footnote, "",
    ]  # fmt: skip


def _measures(plan: Plan, cells: dict) -> list[str]:
    head = (
        "| task | policy | success | mean contact force (N) | peak force (N): mean / max | time to success (s) "
        "| task measure |"
    )
    lines = ["## Forces and task measures, default variant", "", head, "|---|---|---|---|---|---|---|"]
    for task in plan.tasks:
        for fusion in plan.fusions:
            c = cells.get((task, fusion, NOMINAL))
            if c is None:
                continue
            measures = ", ".join(f"{label} {c[k]:.2f}" for k, label in MEASURES.items() if k in c)
            tts = f"{c['time_to_success_s']:.1f}" if c["time_to_success_s"] is not None else "-"
            lines.append(
                f"| `{task}` | {fusion} | {rate(c)} | {c['mean_contact_force']:.1f} | "
                f"{c['mean_peak_force']:.1f} / {c['max_peak_force']:.1f} | {tts} | {measures} |"
            )
    return [*lines, ""]


def _generalization(plan: Plan, cells: dict) -> list[str]:
    columns = sorted({(t, c) for (t, _, c) in cells if Condition(c).spec.table == "generalization"})
    columns = [(t, c) for t in plan.tasks for (tt, c) in columns if tt == t]
    if not columns:
        return []
    head = ["policy", *(f"`{t}` {Condition(c).arg or c}" for t, c in columns)]
    lines = ["## Generalization: policies trained on the default variant, evaluated on the others", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for fusion in plan.fusions:
        rates = " | ".join(rate(cells.get((t, fusion, c))) for t, c in columns)
        lines.append(f"| {policy_name(plan, fusion)} | {rates} |")
    return [*lines, ""]


def _action_steps(plan: Plan, cells: dict) -> list[str]:
    """Success against the actions executed per chunk before replanning, for a plan with ``eval.action_steps``:
    the same checkpoints, each policy's own trained count being its nominal cells."""
    if not plan.eval.action_steps:
        return []
    trained = {policy: plan.policy_fields(policy).get("n_action_steps") for policy in plan.fusions}
    own = sorted({k for k in trained.values() if isinstance(k, int)})
    counts = sorted({*plan.eval.action_steps, *own})
    named = ", ".join([*map(str, own), *(["the policy's default"] if None in trained.values() else [])])

    def condition(policy: str, k: int) -> str | None:
        if k == trained[policy]:
            return NOMINAL
        return Condition.of("actions", str(k)) if k in plan.eval.action_steps else None

    head = "| task | policy | " + " | ".join(f"k = {k}" for k in counts) + " |"
    lines = [f"## Actions executed per chunk: the same checkpoints replanning after k actions (trained with {named})",
             "", head, "|---|---|" + "---|" * len(counts)]  # fmt: skip
    for task in plan.tasks:
        for policy in plan.fusions:
            row = [rate(cells[key]) if (key := (task, policy, condition(policy, k))) in cells else "-" for k in counts]
            lines.append(f"| `{task}` | {policy} | " + " | ".join(row) + " |")
    return [*lines, ""]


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


def _setup(plan: Plan, cells: dict, walls: dict[str, float], machine: dict[str, Any]) -> list[str]:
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


def _training_seeds(plan: Plan) -> str:
    if plan.train.seeds == 1:
        return ""
    return f"; each policy trained with seeds {plan.train.seed}-{plan.train.seed + plan.train.seeds - 1}"


RECORDING_KINDS = ("record", "decode", "tokenizer")  # stages whose time only their markers (or a report) keep


def stage_walls(stages: Path, cells: dict, earlier: dict[str, float]) -> dict[str, float]:
    """Wall seconds per stage: recordings, their decoding and the tokenizer from their markers under ``stages`` if this
    machine ran them, else as an earlier report of these results gave them (``earlier``); trainings and
    evaluations from the cells' result files (which are kept). A policy trained again for some of its
    cells counts both trainings."""
    walls = {name: wall for name, wall in earlier.items() if StageId.parse(name).kind in RECORDING_KINDS}
    for marker in sorted(stages.glob("*.json")) if stages.is_dir() else []:
        stage = StageId.parse(marker.stem.replace("__", "/"))
        if stage.kind in RECORDING_KINDS:
            walls[str(stage)] = json.loads(marker.read_text())["wall_s"]
    trainings: dict[str, dict[str | float, float]] = {}
    evals = {}
    for (task, fusion, condition), cell in sorted(cells.items()):
        trainings.setdefault(str(StageId("train", task, fusion)), {})[training_of(cell)] = cell["train_wall_s"]
        if "wall_s" in cell.get("dagger", {}):
            walls[str(StageId("dagger", task, cell["dagger"]["labelled_run"]))] = cell["dagger"]["wall_s"]
        evals[str(StageId("eval", task, fusion, condition))] = cell["eval_wall_s"]
    return dict(sorted(walls.items())) | {name: sum(runs.values()) for name, runs in trainings.items()} | evals


def write_report(plan: Plan, results: Path, stages: Path) -> Path:
    """Write report.md, results.json and the plots into ``results``; returns the report's path. What only
    an earlier results.json knows (recording and tokenizer times run on another machine, the machine of
    cells that do not name theirs) is kept, so re-rendering committed results changes nothing it knew."""
    cells, references = load_cells(results), load_references(results)
    earlier = json.loads((results / "results.json").read_text()) if (results / "results.json").is_file() else {}
    walls = stage_walls(stages, cells, earlier.get("stage_wall_s", {}))
    unrecorded = earlier.get("machine") or describe(threads=1)  # first written by the machine that ran the cells
    results.mkdir(parents=True, exist_ok=True)
    plot(plan, pool_runs(plan, cells), results)
    (results / "results.json").write_text(json.dumps({
        "plan": plan.name, "machine": unrecorded, "stage_wall_s": walls,
        "cells": [cells[key] for key in sorted(cells)],
        **({"references": [references[key] for key in sorted(references)]} if references else {}),
    }, indent=2))  # fmt: skip
    path = results / "report.md"
    text = render_markdown(plan, cells, walls, unrecorded, references)
    text += "\n![success](success_rate.png)\n\n![peak force](peak_force.png)\n" if cells else ""
    text += "\n![learning curves](learning_curve.png)\n" if cells and plan.eval.curve else ""
    text += (
        "".join(f"\n![robustness {t}](robustness_{t}.png)\n" for t in plan.tasks) if cells and plan.eval.faults else ""
    )
    path.write_text(text)
    return path
