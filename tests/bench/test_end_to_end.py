"""A tiny plan through the real CLIs: record, tokenizer, lerobot-train, lerobot-eval, report; then resume."""

import contextlib
import csv
import hashlib
import io
import json
import shutil
import signal
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from force_adapter_bench.layout import Layout
from force_adapter_bench.ownership import claim_folders
from force_adapter_bench.plan_file import load_plan
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tiny_plan import RECORDED, TINY, copy_finished

BIN = Path(sys.executable).parent


def bench(*args, cwd):
    done = subprocess.run([str(BIN / "force-adapter-bench"), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=900, check=False)  # fmt: skip
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    return done.stdout


def bench_here(*args, cwd, code: int = 0) -> str:
    """``force-adapter-bench`` in this process, from ``cwd``: the same code as the console script (whose
    start-up the fixture's run goes through) without a second interpreter's start-up; its stdout and stderr."""
    from force_adapter_bench.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        returned = main(list(args))
    assert returned == code, (out.getvalue() + err.getvalue())[-3000:]
    return out.getvalue() + err.getvalue()


def stages(plan: Path, output: Path, capsys) -> str:
    """``force-adapter-bench stages``'s listing, in this process (a read-only query: no second start-up)."""
    from force_adapter_bench.cli import main

    capsys.readouterr()
    assert main(["stages", str(plan), "--output", str(output)]) == 0
    return capsys.readouterr().out


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> tuple[Path, str]:
    """The tiny plan, run once: its folder and the run's output."""
    folder = tmp_path_factory.mktemp("tiny")
    (folder / "tiny.toml").write_text(TINY)
    return folder, bench("run", "tiny.toml", "--output", "out", cwd=folder)


def test_a_tiny_plan_runs_end_to_end(tiny_run):
    tmp_path, out = tiny_run
    results = tmp_path / "out" / "results"
    cells = sorted(p.name for p in (results / "cells").glob("*.json"))
    assert cells == ["press_pump__fvlmoe__force_replay.json", "press_pump__fvlmoe__force_zero.json",
                     "press_pump__fvlmoe__nominal.json", "press_pump__none__nominal.json"]  # fmt: skip
    cell = json.loads((results / "cells" / "press_pump__fvlmoe__nominal.json").read_text())
    assert cell["episodes"] == 2 and cell["seeds"] == [100_000, 100_001] and cell["max_peak_force"] >= 0
    none = json.loads((results / "cells" / "press_pump__none__nominal.json").read_text())
    assert cell["parameters"] > none["parameters"] > 0 and (results / cell["video"]).stat().st_size > 0
    weights = Layout(tmp_path / "out", results).checkpoint("press_pump", "fvlmoe") / "model.safetensors"
    zero = json.loads((results / "cells" / "press_pump__fvlmoe__force_zero.json").read_text())
    assert cell["checkpoint_sha256"] == zero["checkpoint_sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert cell["versions"]["lerobot"] == cell["train_versions"]["lerobot"] == metadata.version("lerobot")
    assert [episode["seed"] for episode in cell["per_episode"]] == [100_000, 100_001]
    assert sum(episode["success"] for episode in cell["per_episode"]) == cell["successes"]
    report = (results / "report.md").read_text()
    assert "| pi0 (no force) |" in report and "Force sensitivity" in report and (results / "success_rate.png").is_file()
    references = sorted(p.name for p in (results / "references").glob("*.json"))
    assert references == ["press_pump__blind_expert.json", "press_pump__expert.json"]
    assert "| the scripted expert (reference) |" in report and "fvlmoe vs blind_expert" in report
    assert "success rate, 2 episodes a run" in out and "report: " in out
    logs = tmp_path / "out" / "logs"
    assert "Traceback" not in (logs / "train__press_pump__fvlmoe.log").read_text()


def test_training_seeds_validation_seeds_and_a_decoded_recording_through_the_real_clis(tiny_run):
    """The tiny plan's `none` again, decoded and with a second training seed, on validation seeds: its
    first run trains the very weights of the video run (the decoded copy gives the same samples)."""
    folder = tiny_run[0]
    plan = TINY.replace('name = "tiny"', 'name = "tiny_seeds"').replace('["none", "fvlmoe"]', '["none"]')
    plan = plan.replace("[record]\n", "[record]\ndecode = true\n").replace("[train]\n", "[train]\nseeds = 2\n")
    plan = plan.replace("[eval]\n", "[eval]\nsplit = 'validation'\nvalidation_seed = 70000\ncurve = [2]\n")
    (folder / "tiny_seeds.toml").write_text(plan)
    copy_finished(folder / "out", folder / "seeds", RECORDED)  # finished stages, not run again
    bench_here("run", "tiny_seeds.toml", "--output", "seeds", cwd=folder)
    assert not (folder / "seeds" / "logs" / "record__press_pump.log").exists()
    cells, video = folder / "seeds" / "results" / "cells", folder / "out" / "results" / "cells"
    first, second = (
        json.loads((cells / f"press_pump__{run}__nominal.json").read_text()) for run in ("none", "none_seed1001")
    )
    assert (first["train_seed"], second["train_seed"], first["policy"], second["policy"]) == (
        1000,
        1001,
        "none",
        "none",
    )
    assert first["split"] == "validation" and first["seeds"] == [70_000, 70_001]
    assert (
        first["checkpoint_sha256"]
        == json.loads((video / "press_pump__none__nominal.json").read_text())["checkpoint_sha256"]
    )
    assert second["checkpoint_sha256"] != first["checkpoint_sha256"]
    earlier = json.loads((cells / "press_pump__none_seed1001__step_2.json").read_text())  # the learning curve's
    assert earlier["train_step"] == 2 and second["train_step"] == 4
    assert earlier["checkpoint_sha256"] not in (first["checkpoint_sha256"], second["checkpoint_sha256"])
    reference = json.loads((folder / "seeds" / "results" / "references" / "press_pump__expert.json").read_text())
    assert reference["seeds"] == [70_000, 70_001]
    assert (folder / "seeds" / "data" / "press_pump__images" / "meta" / "info.json").is_file()
    report = (folder / "seeds" / "results" / "report.md").read_text()
    assert "## Training seeds: each policy trained 2 times" in report and "validation seeds 70000-70001" in report
    assert "## Learning curves" in report and (folder / "seeds" / "results" / "learning_curve.png").is_file()


def test_a_dagger_round_through_the_real_clis(tiny_run):
    """A DAgger round of the tiny plan's trained `none`, on the decoded recording: `none` drives 2 episodes on
    the DAgger seeds, the expert labels them, they join the recording, and `none_dagger` trains on all 4."""
    folder = tiny_run[0]
    plan = TINY.replace('name = "tiny"', 'name = "tiny_dagger"').replace(
        '["none", "fvlmoe"]', '["none", "none_dagger"]'
    )
    plan = plan.replace("[record]\n", "[record]\ndecode = true\n")
    (folder / "tiny_dagger.toml").write_text(
        plan + '[variants.none_dagger]\ndagger_of = "none"\n[dagger]\nepisodes = 2\n'
    )
    done = (*RECORDED, "train/press_pump/none", "stages/train__press_pump__none.json",
            "results/cells/press_pump__none__nominal.json", "results/references")  # `none` trained and evaluated  # fmt: skip
    copy_finished(folder / "out", folder / "dagger", done)
    bench_here("run", "tiny_dagger.toml", "--output", "dagger", cwd=folder)
    assert sorted(p.name for p in (folder / "dagger" / "logs").iterdir()) == [
        "dagger__press_pump__none.log", "decode__press_pump.log", "eval__press_pump__none_dagger__nominal.log",
        "train__press_pump__none_dagger.log"]  # fmt: skip
    round_ = folder / "dagger" / "dagger" / "press_pump" / "none"
    assert sorted(p.name for p in (round_ / "labels").iterdir()) == ["seed_200000.npz", "seed_200001.npz"]
    decoded = LeRobotDataset("local/forcesim_press_pump", root=folder / "dagger" / "data" / "press_pump__images")
    labelled = LeRobotDataset("local/forcesim_press_pump_labelled", root=round_ / "labelled")
    merged = LeRobotDataset("local/forcesim_press_pump", root=round_ / "aggregated")
    assert merged.meta.total_episodes == 4 and merged.meta.features == decoded.meta.features
    assert merged.meta.total_frames == decoded.meta.total_frames + labelled.meta.total_frames
    label = np.load(round_ / "labels" / "seed_200000.npz")["action"][0]
    np.testing.assert_array_equal(merged[decoded.meta.total_frames]["action"].numpy(), label)
    cells = folder / "dagger" / "results" / "cells"
    base, dagger = (
        json.loads((cells / f"press_pump__{run}__nominal.json").read_text()) for run in ("none", "none_dagger")
    )
    assert dagger["policy"] == "none_dagger" and dagger["train_seed"] == base["train_seed"] == 1000
    assert dagger["dagger"]["labelled_run"] == "none" and dagger["dagger"]["seeds"] == [200_000, 200_001]
    assert dagger["dagger"]["episodes"] == 2 and dagger["dagger"]["frames"] == labelled.meta.total_frames
    assert 0 <= dagger["dagger"]["policy_successes"] <= 2 and dagger["checkpoint_sha256"] != base["checkpoint_sha256"]
    assert dagger["dagger"]["labelled_sha256"] == base["checkpoint_sha256"]  # the base checkpoint that drove
    config = json.loads((folder / "dagger" / "train" / "press_pump" / "none_dagger" / "checkpoints" / "last"
                         / "pretrained_model" / "train_config.json").read_text())  # fmt: skip
    assert config["dataset"]["root"] == str(round_ / "aggregated")
    report = (folder / "dagger" / "results" / "report.md").read_text()
    assert "- none_dagger: none trained again (same settings and training seeds) on the recording plus 2" in report


def test_the_router_command_profiles_a_trained_fvlmoe_checkpoint_and_refuses_others(tiny_run, capsys):
    from force_adapter_bench.cli import main

    folder = tiny_run[0]
    checkpoint = folder / "out" / "train" / "press_pump" / "fvlmoe" / "checkpoints" / "last" / "pretrained_model"
    args = ["router", str(checkpoint), "--task", "press_pump", "--episodes", "2", "--bins", "10"]
    assert main([*args, "--output", str(folder / "router")]) == 0  # in this process: no second start-up
    assert "episodes succeeded" in capsys.readouterr().out
    rows = list(csv.DictReader((folder / "router" / "router_press_pump.csv").open()))
    assert len(rows) == 10 and all(row["episodes"] == "2" for row in rows)  # every episode reaches every bin
    for row in rows:
        assert sum(float(row[f"top1_share_{e}"]) for e in range(4)) == pytest.approx(1.0, abs=1e-5)
        top1 = sum(float(row[f"top1_prob_{e}"]) for e in range(4))
        assert 0.25 <= top1 <= 1.0  # the top-1 probability of 4 experts
    summary = json.loads((folder / "router" / "router_press_pump.json").read_text())
    assert summary["seeds"] == [100_000, 100_001] and (folder / "router" / "router_press_pump.png").stat().st_size

    none = checkpoint.parents[3] / "none" / "checkpoints" / "last" / "pretrained_model"
    assert main(["router", str(none), "--task", "press_pump"]) == 2
    assert "is not an fvlmoe policy (fusion: none)" in capsys.readouterr().err


def test_a_results_folder_of_another_plan_is_refused(tmp_path, capsys):
    from force_adapter_bench.cli import main  # in this process: the command's own code, without its start-up

    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "other.toml").write_text(TINY.replace('name = "tiny"', 'name = "other"'))
    out = tmp_path / "out"
    assert main(["stages", str(tmp_path / "tiny.toml"), "--output", str(out)]) == 0
    assert not out.exists()  # a read-only query claims nothing: another plan may still use the folder
    claim_folders(Layout(out.resolve(), (out / "results").resolve()), load_plan(tmp_path / "tiny.toml"))  # as a run
    for command in ("stages", "run"):
        assert main([command, str(tmp_path / "other.toml"), "--output", str(out)]) == 2
        assert "holds the results of a different plan, 'tiny'" in capsys.readouterr().err


def test_a_cut_off_training_resumes_where_its_folder_is_now(tiny_run, capsys):
    """A training cut off after its first checkpoint continues from it, finished cells are kept; and so in a
    copied run, whose checkpoints name the original's paths (resuming wrote there and then failed)."""
    tmp_path, _ = tiny_run
    moved, away = tmp_path / "moved", tmp_path / "away"
    shutil.copytree(tmp_path / "out", moved, symlinks=True)
    (tmp_path / "out").rename(away)  # the original is gone: nothing may be written where it was
    try:
        train, cells = moved / "train" / "press_pump" / "fvlmoe" / "checkpoints", moved / "results" / "cells"
        shutil.rmtree(train / "000004")
        (train / "last").unlink()
        (train / "last").symlink_to("000002")
        (moved / "stages" / "train__press_pump__fvlmoe.json").unlink()
        (cells / "press_pump__fvlmoe__force_zero.json").unlink()  # which needs the training
        (cells / "press_pump__none__nominal.json").unlink()  # a copied finished training's
        kept = (cells / "press_pump__fvlmoe__nominal.json").stat().st_mtime_ns
        listing = stages(tmp_path / "tiny.toml", moved, capsys)
        assert sorted(line.split()[0] for line in listing.splitlines() if line.endswith("to run")) == [
            "eval/press_pump/fvlmoe/force_zero", "eval/press_pump/none/nominal", "train/press_pump/fvlmoe"]  # fmt: skip
        bench("run", "tiny.toml", "--output", "moved", cwd=tmp_path)
        assert not (tmp_path / "out").exists()
        assert "--resume=true" in (moved / "logs" / "train__press_pump__fvlmoe.log").read_text()
        assert (train / "000004").is_dir() and (cells / "press_pump__fvlmoe__force_zero.json").is_file()
        assert (cells / "press_pump__fvlmoe__nominal.json").stat().st_mtime_ns == kept
        assert "to run" not in stages(tmp_path / "tiny.toml", moved, capsys)
        config = json.loads((train / "000004" / "pretrained_model" / "train_config.json").read_text())
        assert config["output_dir"] == str(moved / "train" / "press_pump" / "fvlmoe")
        assert config["dataset"]["root"] == str(moved / "data" / "press_pump")
        assert config["policy"]["tokenizer"] == str(moved / "tokenizer")
        assert json.loads((cells / "press_pump__none__nominal.json").read_text())["episodes"] == 2
    finally:
        away.rename(tmp_path / "out")


def running_commands_naming(folder: Path) -> list[str]:
    """The command lines of this machine's processes that name ``folder``."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            line = cmdline.read_bytes().replace(b"\0", b" ").decode()
        except OSError:  # it ended meanwhile
            continue
        if str(folder) in line:
            found.append(line)
    return found


def test_a_terminated_run_stops_its_stages_subprocesses(tmp_path):
    """A run killed by a timeout (SIGTERM) left its subprocess running, in a session of its own: a rerun's
    resumed training then trained beside the old one in the same folder (issue 27 item 2)."""
    # A recording far longer than the test waits: it cannot finish before the signal, however fast the machine.
    (tmp_path / "tiny.toml").write_text(TINY.replace("[record]\nepisodes = 2\n", "[record]\nepisodes = 2000\n"))
    log = tmp_path / "out" / "logs" / "record__press_pump.log"
    run = subprocess.Popen([str(BIN / "force-adapter-bench"), "run", "tiny.toml", "--output", "out"], cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 300
    while not (log.is_file() and "forcesim-record" in log.read_text()):
        assert time.monotonic() < deadline and run.poll() is None, "the recording never started"
        time.sleep(0.2)
    time.sleep(2)  # the recording is under way
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 128 + signal.SIGTERM and "interrupted (SIGTERM); run the same command again" in err
    assert running_commands_naming(tmp_path) == []
    assert not (tmp_path / "out" / "stages" / "record__press_pump.json").exists()  # nothing marked finished


def test_checkpoints_trained_already_are_evaluated_then_shown_side_by_side_and_a_changed_one_is_refused(
    tiny_run, capsys, monkeypatch
):
    """The demo's first part on the tiny run's checkpoints: a plan of two checkpoint variants, evaluated
    only (no recording, tokenizer or training), its summary with the paired test and the expert rows."""
    from force_adapter_bench.cli import main

    folder = tiny_run[0]
    digests = {}
    for run in ("none", "fvlmoe"):
        trained = folder / "out" / "train" / "press_pump" / run / "checkpoints" / "last" / "pretrained_model"
        shutil.copytree(trained, folder / "policies" / run)
        digests[run] = hashlib.sha256((trained / "model.safetensors").read_bytes()).hexdigest()
    variants = "".join(f'[variants.shipped_{run}]\nfusion = "{run}"\ncheckpoint = "policies/{run}"\n'
                       f'sha256 = "{digests[run]}"\n' for run in digests)  # fmt: skip
    plan = TINY.replace('name = "tiny"', 'name = "tiny_shipped"\nprimary = [["shipped_fvlmoe", "shipped_none"]]')
    plan = plan.replace('["none", "fvlmoe"]', '["shipped_none", "shipped_fvlmoe"]').replace(
        "[record]", variants + "[record]"
    )
    plan = plan.replace("[eval]\n", "[eval]\nreplayed_force = false\n")
    (folder / "shipped.toml").write_text(plan)
    copy_finished(folder / "out", folder / "shipped", ("results/references",))  # the same seeds: the same rows
    out = bench_here("run", "shipped.toml", "--output", "shipped", cwd=folder)
    assert sorted(p.name for p in (folder / "shipped" / "stages").glob("*.json")) == []  # no stage but cells ran
    assert not (folder / "shipped" / "data").exists() and not (folder / "shipped" / "train").exists()
    cells = folder / "shipped" / "results" / "cells"
    cell = json.loads((cells / "press_pump__shipped_fvlmoe__nominal.json").read_text())
    assert cell["checkpoint_sha256"] == cell["training_sha256"] == digests["fvlmoe"] and cell["train_step"] == 4
    assert cell["pretrained"] == "policies/fvlmoe" and "train_wall_s" not in cell and cell["train_seed"] == 1000
    assert sorted(p.name for p in cells.glob("*.json")) == [
        "press_pump__shipped_fvlmoe__force_zero.json", "press_pump__shipped_fvlmoe__nominal.json",
        "press_pump__shipped_none__nominal.json",
    ]  # fmt: skip
    assert "shipped_fvlmoe (force zeroed)" in out and "scripted expert" in out and "scripted blind_expert" in out
    assert "shipped_fvlmoe - shipped_none on press_pump:" in out and "(Holm " in out

    capsys.readouterr()
    monkeypatch.chdir(folder)  # the plan's checkpoint folders are the working directory's
    args = [
        "video",
        str(folder / "shipped.toml"),
        "shipped_none",
        "shipped_fvlmoe",
        "--output",
        str(folder / "shipped"),
    ]
    assert main(args) == 0
    video = folder / "shipped" / "results" / "videos" / "press_pump__shipped_none__shipped_fvlmoe__seed100000.mp4"
    first = capsys.readouterr().out
    assert f"video: {video}" in first and "scene 100000 of press_pump: shipped_none " in first
    assert main(args) == 0 and capsys.readouterr().out == first  # its rollouts are seeded: the same episodes
    import imageio.v3 as iio

    frames = iio.imread(video, plugin="pyav")
    assert frames.ndim == 4 and frames.shape[0] >= 2 and frames.shape[-1] == 3
    assert main([*args, "--episode", "2"]) == 2 and "--episode must be in 0..1" in capsys.readouterr().err

    weights = folder / "policies" / "fvlmoe" / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:-1] + b" ")  # a changed file: refused before any stage runs
    (cells / "press_pump__shipped_fvlmoe__force_zero.json").unlink()
    refused = bench_here("run", "shipped.toml", "--output", "shipped", cwd=folder, code=2)
    assert (
        f"{weights.relative_to(folder)} has SHA-256 " in refused and f"not the {digests['fvlmoe']} the plan" in refused
    )
    assert not (cells / "press_pump__shipped_fvlmoe__force_zero.json").exists()


def test_a_trained_runs_nominal_cell_keeps_its_training_loss_and_the_report_plots_it(tiny_run):
    results = tiny_run[0] / "out" / "results"
    cell = json.loads((results / "cells" / "press_pump__fvlmoe__nominal.json").read_text())
    assert [step for step, _ in cell["train_losses"]] == [1, 2, 3, 4] and all(
        loss > 0 for _, loss in cell["train_losses"]
    )
    zero = json.loads((results / "cells" / "press_pump__fvlmoe__force_zero.json").read_text())
    assert "train_losses" not in zero  # once a run
    report = (results / "report.md").read_text()
    assert "## Training loss" in report and "![training loss](training_loss.png)" in report
    assert (results / "training_loss.png").stat().st_size > 0
