"""The report's tables: success per task and policy (the paper's Table 1) with the scripted experts' rows,
the claim per task, force sensitivity, the force and task measures, generalization (the paper's Table 3)
and the actions executed per chunk. Each rate carries its Wilson 95% interval."""

from __future__ import annotations

from itertools import pairwise

from force_adapter.fusions import FUSIONS

from .cells import rate
from .conditions import FORCE_REPLAY, FORCE_ZERO, NOMINAL, Condition
from .plan import VALIDATION, Plan
from .stats import intervals_overlap, wilson_interval

VARIANT_NAMES = {"fvlmoe_history": "FVLMoE + force history", "fvlmoe_future_force": "FVLMoE + future-force prediction"}


BASE_NAMES = {"pi0_force": "pi0", "pi05_force": "pi05", "smolvla_force": "SmolVLA"}


def policy_name(plan: Plan, fusion: str) -> str:
    """A compared policy's row label, naming the plan's base policy (pi0, pi05, SmolVLA)."""
    base = BASE_NAMES.get(plan.policy_type, plan.policy_type)
    if fusion in FUSIONS:
        return FUSIONS[fusion].label.format(base=base)
    checkpoint = plan.pretrained(fusion)
    if checkpoint is not None:  # trained elsewhere: its fusion's name and where it is
        return f"{FUSIONS[plan.fusion_of(fusion)].label.format(base=base)}, trained: `{checkpoint}`"
    return VARIANT_NAMES.get(fusion, fusion)


MEASURES = {
    "insertion_depth_mm": "insertion depth (mm)", "max_stroke_fraction": "stroke fraction",
    "wiped_fraction": "wiped fraction", "in_band_fraction": "in-band fraction",
}  # fmt: skip


REFERENCE_NAMES = {"expert": "the scripted expert (reference)", "blind_expert": "the same expert ignoring its sensor"}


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


def _average(row: list[dict | None]) -> str:
    """The pooled rate of a row of cells with its interval, once every cell is there."""
    if any(c is None for c in row):
        return "-"
    k, n = sum(c["successes"] for c in row), sum(c["episodes"] for c in row)
    low, high = wilson_interval(k, n)
    return f"{100 * k / n:.1f}% [{100 * low:.0f}-{100 * high:.0f}]"


def main_table(plan: Plan, cells: dict, references: dict) -> list[str]:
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


def ordering(plan: Plan, cells: dict) -> list[str]:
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


def sensitivity(plan: Plan, cells: dict) -> list[str]:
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


def measures(plan: Plan, cells: dict) -> list[str]:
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


def generalization(plan: Plan, cells: dict) -> list[str]:
    columns = sorted({(t, c) for (t, _, c) in cells if Condition(c).spec.table == "generalization"})
    columns = [(t, c) for t in plan.tasks for (tt, c) in columns if tt == t]
    if not columns:
        return []
    head = ["policy", *(f"`{t}` {Condition(c).label}" for t, c in columns)]
    lines = ["## Generalization: policies trained on the default variant, evaluated on the others", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for fusion in plan.fusions:
        rates = " | ".join(rate(cells.get((t, fusion, c))) for t, c in columns)
        lines.append(f"| {policy_name(plan, fusion)} | {rates} |")
    return [*lines, ""]


def action_steps(plan: Plan, cells: dict) -> list[str]:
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
