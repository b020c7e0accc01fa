"""``force-adapter-bench``: the closed-loop benchmark, from recording to report, resumable.

    force-adapter-bench run demo                      # the shipped demo plan, under outputs/bench/demo
    force-adapter-bench run paper --results benchmarks/results/closed_loop/paper
    force-adapter-bench report paper --results ...    # the report of the cells finished so far
    force-adapter-bench stages demo                   # what a run would do now
    force-adapter-bench router <checkpoint> --task insert_plug   # FVLMoE's routing over the task
    force-adapter-bench compare <cell.json> <baseline cell.json>  # two cells of any plans (paired if same seeds)
    force-adapter-bench video demo shipped_none shipped_fvlmoe   # two runs on one scene, side by side

Run it again after an interruption: finished stages are skipped, a training continues from its
last checkpoint.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from lerobot_env_forcesim.scene import WRIST_CAMERAS
from lerobot_env_forcesim.tasks import TASKS

from .cells import rate
from .executors import Executor, LocalExecutor
from .layout import Layout
from .ownership import check_folders, check_foreign, claim_folders, exclusive_use
from .plan import EvalPlan, Plan
from .plan_file import load_plan, shipped_plans
from .pooling import pool_runs
from .processes import ProcessRunner, StageFailed, Terminated, subprocess_env, terminations_interrupt
from .report import load_cells, write_report
from .stages import stage_graph
from .work import check_pretrained


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="force-adapter-bench", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for name, text in (("run", "run every unfinished stage, then write the report"),
                       ("report", "write the report of the finished cells"),
                       ("stages", "list the stages and whether each has work left")):  # fmt: skip
        sub = commands.add_parser(name, help=text)
        sub.add_argument("plan", help=f"a shipped plan ({', '.join(shipped_plans())}) or a .toml file")
        sub.add_argument("--output", type=Path, help="datasets, checkpoints, logs (default: outputs/bench/<plan>)")
        sub.add_argument("--results", type=Path, help="cell results, report, plots (default: <output>/results)")
        if name == "run":
            sub.add_argument(
                "--jobs",
                type=int,
                default=2,
                help="stages run at once, one thread each (default 2; "
                "with --executor ray and no --address: the CPUs of the Ray instance it starts)",
            )
            sub.add_argument(
                "--executor",
                choices=("local", "ray"),
                default="local",
                help="where the stages run: threads on this machine (default), or a Ray cluster",
            )
            sub.add_argument(
                "--address",
                help="with --executor ray: HOST:PORT of a running Ray cluster's head, "
                "whose nodes all mount --output and --results (default: a Ray instance on this machine)",
            )
            sub.add_argument("--device", default="cpu", help="torch device for training and evaluation (cpu, cuda)")
            sub.add_argument("--adopt", action="store_true",
                             help="run in --output/--results folders that hold files no run of the bench made "
                                  "(it still deletes only folders of stages it began)")  # fmt: skip
    video = commands.add_parser("video", help="a side-by-side video of trained runs on one scene of the plan's "
                                "seeds, with the force each one felt")  # fmt: skip
    video.add_argument("plan", help="the plan whose runs are shown (its trained or shipped checkpoints)")
    video.add_argument("runs", nargs="+", help="the runs, left to right")
    video.add_argument("--output", type=Path, help="the plan's run folder (default: outputs/bench/<plan>)")
    video.add_argument("--results", type=Path, help="where videos/ is written (default: <output>/results)")
    video.add_argument("--task", help="the task (default: the plan's first)")
    video.add_argument("--episode", type=int, default=0, help="which of the plan's evaluation scenes (default 0)")
    video.add_argument("--device", default="cpu")
    router = commands.add_parser("router", help="FVLMoE's top-1 routing over a task's progress (CSV, PNG)")
    router.add_argument("checkpoint", type=Path, help="a trained fvlmoe pi0_force checkpoint (pretrained_model)")
    router.add_argument("--task", required=True, choices=sorted(TASKS))
    router.add_argument("--episodes", type=int, default=20, help="rollouts to average over (default 20)")
    router.add_argument("--seed", type=int, default=EvalPlan.seed, help="first rollout's seed (default: the plans')")
    router.add_argument("--bins", type=int, default=100, help="task-progress bins (default 100)")
    router.add_argument("--output", type=Path, default=Path("outputs/router"), help="folder of the CSV and PNG")
    router.add_argument("--device", default="cpu")
    router.add_argument("--wrist-camera", default="legacy", choices=sorted(WRIST_CAMERAS),
                        help="the simulator's wrist camera the policy was trained with: its plan's wrist_camera")  # fmt: skip
    versus = commands.add_parser("compare", help="two cells' success: paired (McNemar) if both kept their outcomes "
                                 "on the same seeds, else unpaired (Fisher)")  # fmt: skip
    versus.add_argument("cell", type=Path, help="a cell's result (<results>/cells/<task>__<run>__<condition>.json)")
    versus.add_argument("baseline", type=Path, help="the cell it is compared with, of the same task")
    versus.add_argument("--json", action="store_true", help="print the comparison as JSON")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "router":
        return run_router(args)
    if args.command == "compare":
        return run_compare(args)
    if args.command == "video":
        return run_video(args)
    try:
        plan = load_plan(args.plan)
        layout = _layout(args, plan)
        if args.command == "report" and not any((layout.results / "cells").glob("*.json")):
            raise ValueError(f"no finished cells in {layout.results / 'cells'}: run the plan first, or give "
                             "--results the folder that holds its cells")  # fmt: skip
        if args.command == "run" and args.jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
        if args.command == "run" and args.address is not None and args.executor != "ray":
            raise ValueError("--address names a Ray cluster: use it with --executor ray")
        if args.command == "run" and plan.resources_of("train", args.device).gpus > 1 and args.device == "cpu":
            raise ValueError(f"[resources.train] gpus = {plan.resources['train'].gpus:g} trains on several GPUs: "
                             "run with --device cuda")  # fmt: skip
        if args.command == "stages":  # a read-only query: it claims nothing
            check_folders(layout, plan)
            for stage in stage_graph(plan, layout, "cpu"):
                print(f"{stage.name:50s} {'to run' if stage.has_work else 'done'}")
            return 0
        if not getattr(args, "adopt", False):  # before the lock file is made in a folder that is not ours
            check_foreign(layout)
        if args.command == "report" and not layout.output.exists():  # no run there: only the results are written
            layout = Layout(output=layout.results, results=layout.results)
        with exclusive_use(layout.output) as lock:
            claim_folders(layout, plan, adopt=True)
            if args.command == "run":
                stages = stage_graph(plan, layout, args.device)
                check_pretrained(plan, layout)
                with terminations_interrupt():
                    executor(args, layout, lock).run(stages, plan, layout)
            report = write_report(plan, layout.results, layout.output / "stages")
    except (OSError, ValueError, StageFailed) as error:
        print(f"force-adapter-bench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:  # the running subprocesses were stopped first (run_stages)
        print(f"force-adapter-bench: interrupted{f' ({interrupt})' if isinstance(interrupt, Terminated) else ''}; "
              "run the same command again to continue", file=sys.stderr)  # fmt: skip
        return 128 + interrupt.signum if isinstance(interrupt, Terminated) else 130
    print_summary(plan, layout, report)
    return 0


def executor(args: argparse.Namespace, layout: Layout, lock: int) -> Executor:
    """The executor ``--executor`` names; the local one passes the folder lock to every subprocess."""
    if args.executor == "local":
        return LocalExecutor(args.jobs, ProcessRunner(subprocess_env(threads=1), cwd=layout.output, keep_fds=(lock,)))
    try:
        from .executors.ray import RayExecutor
    except ImportError as error:
        raise ValueError(f"--executor ray needs Ray ({error}): pip install 'force-adapter-bench[ray]'") from None
    return RayExecutor(address=args.address, cpus=None if args.address else args.jobs, device=args.device)


def _layout(args: argparse.Namespace, plan: Plan) -> Layout:
    """The folders ``--output`` and ``--results`` name (default: ``outputs/bench/<plan>`` and its ``results``)."""
    output = args.output or Path("outputs") / "bench" / plan.name
    return Layout(output=output.resolve(), results=(args.results or output / "results").resolve())


def run_video(args: argparse.Namespace) -> int:
    from .commands import evaluated_checkpoint
    from .conditions import NOMINAL
    from .layout import folder_name
    from .rollouts import loaded
    from .video import side_by_side

    try:
        plan = load_plan(args.plan)
        layout = _layout(args, plan)
        task = args.task or plan.tasks[0]
        if task not in plan.tasks:
            raise ValueError(f"--task {task!r} is not one of the plan's tasks {list(plan.tasks)}")
        if not 0 <= args.episode < plan.eval.episodes:
            raise ValueError(
                f"--episode must be in 0..{plan.eval.episodes - 1} (the plan's scenes), got {args.episode}"
            )
        seed = plan.eval.seeds[args.episode]
        rollouts = {}
        for run in args.runs:
            plan.policy_of(run)  # a run of the plan, or a KeyError naming them
            checkpoint = evaluated_checkpoint(plan, layout, task, run, NOMINAL)
            if not (checkpoint / "model.safetensors").is_file():
                raise ValueError(f"run {run!r} has no trained checkpoint at {checkpoint}: run the plan first")
            with loaded(checkpoint, task, args.device, plan.wrist_camera) as roller:
                rollouts[run] = roller.run(seed, keep=True)
        name = "__".join(map(folder_name, (task, *args.runs, f"seed{seed}")))
        path = side_by_side(rollouts, layout.results / "videos" / f"{name}.mp4")
    except (OSError, ValueError, KeyError) as error:
        print(f"force-adapter-bench: error: {error}", file=sys.stderr)
        return 2
    outcomes = ", ".join(f"{run} {'succeeded' if r.success else 'failed'}" for run, r in rollouts.items())
    print(f"scene {seed} of {task}: {outcomes}\nvideo: {path}")
    return 0


def run_router(args: argparse.Namespace) -> int:
    from .router import collect, profile, write_profile

    try:
        for name in ("episodes", "bins"):
            if getattr(args, name) < 1:
                raise ValueError(f"--{name} must be >= 1, got {getattr(args, name)}")
        if not (args.checkpoint / "config.json").is_file():
            raise FileNotFoundError(f"{args.checkpoint} is not a checkpoint folder (no config.json)")
        episodes = collect(args.checkpoint.resolve(), args.task, args.episodes, args.seed, args.device,
                           args.wrist_camera)  # fmt: skip
        num_experts = json.loads((args.checkpoint / "config.json").read_text())["force_adapter"]["num_experts"]
        summary = {
            "checkpoint": _portable(args.checkpoint), "task": args.task, "episodes": len(episodes), "bins": args.bins,
            "seeds": [e.seed for e in episodes], "successes": sum(e.success for e in episodes),
            "lengths": [e.length for e in episodes], "num_experts": num_experts,
        }  # fmt: skip
        paths = write_profile(profile(episodes, num_experts, args.bins), args.output, args.task, summary)
    except (OSError, ValueError) as error:
        print(f"force-adapter-bench: error: {error}", file=sys.stderr)
        return 2
    print(f"{summary['successes']}/{len(episodes)} episodes succeeded; " + ", ".join(str(p) for p in paths))
    return 0


def run_compare(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from .comparisons import compare_cells, describe

    try:
        cells = [_read_cell(path) for path in (args.cell, args.baseline)]
        names = tuple(f"{path.parents[1].name}/{path.stem}" for path in (args.cell.resolve(), args.baseline.resolve()))
        comparison = compare_cells(*cells, names)
    except (OSError, ValueError) as error:  # json's decode error is a ValueError
        print(f"force-adapter-bench: error: {error}", file=sys.stderr)
        return 2
    print(json.dumps(asdict(comparison), indent=2) if args.json else describe(comparison))
    return 0


def _portable(path: Path) -> str:
    """A path as a result file keeps it: relative to the working folder where it lies inside it, so that a
    committed result names no machine's folders."""
    resolved = path.resolve()
    return str(resolved.relative_to(Path.cwd())) if resolved.is_relative_to(Path.cwd()) else str(path)


def _read_cell(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except ValueError as error:  # json's decode error, an empty file's included
        raise ValueError(f"{path} is not a JSON cell: {error}") from None


def print_summary(plan: Plan, layout: Layout, report: Path) -> None:
    """The nominal success of each compared policy (its training seeds pooled as in the report), with its force
    zeroed where measured, the scripted experts on the same scenes, and the primary comparisons' tests."""
    from .commands import REFERENCES
    from .comparisons import comparisons
    from .conditions import FORCE_ZERO, NOMINAL
    from .report import load_references

    cells, references = load_cells(layout.results), load_references(layout.results)
    pooled = pool_runs(plan, cells)
    rows = [(name, [pooled.get((task, name, NOMINAL)) for task in plan.tasks]) for name in plan.fusions]
    rows += [(f"{name} (force zeroed)", found) for name in plan.fusions
             if any(found := [pooled.get((task, name, FORCE_ZERO)) for task in plan.tasks])]  # fmt: skip
    rows += [(f"scripted {expert}", found) for expert in REFERENCES
             if any(found := [references.get((task, expert, NOMINAL)) for task in plan.tasks])]  # fmt: skip
    width = max(len(name) for name, _ in rows)
    runs = f", {plan.train.seeds} training seeds pooled" if plan.train.seeds > 1 else ""
    seeds = plan.eval.seeds
    print(f"\nsuccess rate, {plan.eval.episodes} episodes a run ({plan.eval.split} seeds {seeds[0]}-{seeds[-1]})"
          f"{runs} [Wilson 95% interval]")  # fmt: skip
    print(" " * (width + 2) + "".join(f"{t:>22}" for t in plan.tasks))
    for name, found in rows:
        print(f"{name:<{width + 2}}" + "".join(f"{_counted(cell):>22}" for cell in found))
    if runs:
        print("(- : a policy with a training seed still to evaluate; the report gives each seed)")
    for c in (c for c in comparisons(plan, pooled, references) if c.primary):
        test = f"McNemar p = {c.p_value:.2g}" if c.discordant else f"Fisher p = {c.p_value:.2g}"
        print(f"{c.policy} - {c.baseline} on {c.task}: {100 * c.difference:+.0f} points "
              f"[{100 * c.interval[0]:+.0f}, {100 * c.interval[1]:+.0f}], {test} (Holm {c.adjusted_p:.2g})")  # fmt: skip
    print(f"\nreport: {report}")
    if (layout.results / "success_rate.png").is_file():
        print(f"plot:   {layout.results / 'success_rate.png'}")
    videos = sorted(
        (c["condition"] != "nominal", not plan.has_fvlmoe(c["fusion"]), c["video"])
        for c in cells.values()
        if c.get("video")
    )
    if videos:
        print(f"video:  {layout.results / videos[0][-1]}")


def _counted(cell: dict | None) -> str:
    return "-" if cell is None else f"{cell['successes']}/{cell['episodes']} {rate(cell)}"
