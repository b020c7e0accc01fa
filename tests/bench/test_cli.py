"""The command line: its refusals (what it says, and that it leaves nothing behind) and its `compare`."""

import json
import re

import pytest
from bench_cells import cell
from force_adapter_bench.cli import main


def test_a_report_without_finished_cells_is_refused_and_writes_nothing(tmp_path, capsys):
    output = tmp_path / "typo"
    assert main(["report", "demo", "--output", str(output)]) == 2
    error = capsys.readouterr().err
    assert f"no finished cells in {output.resolve() / 'results' / 'cells'}" in error and "--results" in error
    assert not output.exists()


def test_a_preview_and_a_refused_run_leave_the_output_folder_unclaimed(tmp_path, capsys):
    """So that a previewed plan can still be edited: only a run (or a report) makes a folder the plan's."""
    output = tmp_path / "out"
    assert main(["stages", "demo", "--output", str(output)]) == 0
    assert "record/press_pump" in capsys.readouterr().out and not output.exists()
    assert main(["run", "demo", "--output", str(output), "--jobs", "0"]) == 2
    assert "--jobs must be >= 1, got 0" in capsys.readouterr().err and not output.exists()


def outcomes_cell(task, wins, seeds, condition="nominal"):
    """A cell of ``len(seeds)`` episodes that succeeded on the seeds in ``wins``."""
    per_episode = [{"seed": s, "success": s in wins, "peak_force": 5.0} for s in seeds]
    return cell(task, "fvlmoe", condition, len(wins), len(seeds), per_episode=per_episode)


def write(folder, c):
    path = folder / "cells" / f"{c['task']}__{c['fusion']}__{c['condition']}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(c))
    return str(path)


def test_compare_pairs_two_plans_cells_on_their_shared_seeds(tmp_path, capsys):
    seeds = range(50_000, 50_020)
    # 10 seeds only the new recipe wins, 2 only the old one, 3 both: McNemar's exact p = 2 * 79 / 4096
    new = write(tmp_path / "recipe_data", outcomes_cell("press_pump", {*seeds[:10], *seeds[12:15]}, seeds))
    old = write(tmp_path / "recipe_steps", outcomes_cell("press_pump", {*seeds[10:15]}, seeds, "step_3000"))
    assert main(["compare", new, old]) == 0
    line = capsys.readouterr().out
    assert line.startswith("recipe_data/press_pump__fvlmoe__nominal vs recipe_steps/press_pump__fvlmoe__step_3000")
    assert (
        "(press_pump, nominal vs step_3000): 13/20 vs 5/20 on the same 20 seeds, only one succeeded: 10 vs 2;" in line
    )
    assert "+40 pts" in line and "McNemar p = 0.0386" in line
    assert main(["compare", new, old, "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["discordant"] == [10, 2] and result["p_value"] == pytest.approx(158 / 4096)


def test_compare_of_cells_without_outcomes_is_unpaired(tmp_path, capsys):
    a = write(tmp_path / "a", cell("press_pump", "fvlmoe", "nominal", 25, 50))
    b = write(tmp_path / "b", cell("press_pump", "none", "nominal", 10, 50))
    assert main(["compare", a, b]) == 0
    line = capsys.readouterr().out
    assert "25/50 vs 10/50, unpaired; +30 pts" in line and "Fisher p = 0.00305" in line


def test_compare_refuses_cells_of_two_tasks_and_files_that_are_not_cells(tmp_path, capsys):
    a = write(tmp_path / "a", cell("press_pump", "fvlmoe", "nominal", 2, 4))
    b = write(tmp_path / "b", cell("wipe_board", "none", "nominal", 1, 4))
    assert main(["compare", a, b]) == 2
    assert "different tasks: 'press_pump' (a/press_pump__fvlmoe__nominal) and 'wipe_board'" in capsys.readouterr().err
    (tmp_path / "plan.json").write_text(json.dumps({"name": "demo"}))
    assert main(["compare", a, str(tmp_path / "plan.json")]) == 2
    assert (
        "is not a benchmark cell: it has no ['condition', 'episodes', 'successes', 'task']" in capsys.readouterr().err
    )


def test_the_summary_pools_every_training_seed_and_a_report_writes_only_its_results(tmp_path, capsys, monkeypatch):
    """The summary showed each policy's first training seed only, headed as the result; `report` made
    ``outputs/`` in the folder it ran from."""
    from bench_cells import write_cells

    plan = tmp_path / "three.toml"
    plan.write_text('name = "three"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n'
                    "[train]\nseeds = 3\n[eval]\nepisodes = 4\n")  # fmt: skip
    results = tmp_path / "results"
    cells = [cell("press_pump", run, "nominal", k) for run, k in (
        ("none", 0), ("none_seed1001", 1), ("none_seed1002", 2), ("fvlmoe", 4), ("fvlmoe_seed1001", 3))]  # fmt: skip
    write_cells(results, cells)
    monkeypatch.chdir(tmp_path)
    assert main(["report", str(plan), "--results", str(results)]) == 0
    out = capsys.readouterr().out
    assert "4 episodes a run (evaluation seeds 100000-100003), 3 training seeds pooled" in out
    lines = [line.split(None, 1) for line in out.splitlines() if line.startswith(("none", "fvlmoe"))]
    rows = {name: rest.strip() for name, rest in lines}
    assert rows == {"none": "3/12 25% [9-53]", "fvlmoe": "-"}  # fvlmoe's third seed is not evaluated yet
    assert not (tmp_path / "outputs").exists() and (results / "report.md").is_file()


@pytest.mark.parametrize(
    ("change", "message"),
    [({"successes": 80}, r"0 <= successes <= episodes and episodes > 0, got 80 of 20"),
     ({"episodes": 0, "successes": 0}, "got 0 of 0"), ({"successes": "13"}, "got '13' of 20"),
     ({"successes": float("nan")}, "got nan of 20"),
     ({"per_episode_successes": 5}, r"per_episode holds 20 episodes \(20 distinct seeds, 5 successes\), the counts say 13"),
     ({"duplicate_seed": True}, r"per_episode holds 20 episodes \(19 distinct seeds"),
     ({"per_episode": "all"}, "per_episode must be a list of")],
)  # fmt: skip
def test_compare_refuses_an_inconsistent_cell_naming_it(tmp_path, capsys, change, message):
    """80 of 50 successes, outcomes that disagree with the counts, or repeated seeds were compared; a zero,
    string or NaN count ended in a traceback."""
    seeds = range(50_000, 50_020)
    c = outcomes_cell("press_pump", set(seeds[:13]), seeds)
    if "per_episode_successes" in change:
        c["per_episode"] = [dict(e, success=i < 5) for i, e in enumerate(c["per_episode"])]
    elif "duplicate_seed" in change:
        c["per_episode"][1]["seed"] = c["per_episode"][0]["seed"]
    else:
        c |= change
    bad = write(tmp_path / "bad", c)
    good = write(tmp_path / "good", outcomes_cell("press_pump", set(seeds[:5]), seeds))
    assert main(["compare", bad, good]) == 2
    error = capsys.readouterr().err
    assert re.search(message, error) and "Traceback" not in error


def test_compare_names_an_empty_or_broken_file(tmp_path, capsys):
    empty = tmp_path / "empty.json"
    empty.write_text("")
    good = write(tmp_path / "good", outcomes_cell("press_pump", {1}, range(3)))
    assert main(["compare", str(empty), good]) == 2
    assert f"{empty} is not a JSON cell" in capsys.readouterr().err
