"""The Ray executor on a real local cluster: a head and a worker node on this machine, in processes of their own.

The tiny plan runs once with the local executor and once on the cluster, its first training's Ray worker
killed outright mid-training; the rerun resumes it, and the cells are the local run's, bit for bit (wall
times and the machine aside).
"""

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from force_adapter_bench.checkpoints import intact_checkpoint
from force_adapter_bench.cli import main
from tiny_plan import RECORDED, TINY, copy_finished

BIN = Path(sys.executable).parent
PLAN = TINY.replace("[eval]\n", "[eval]\nsensitivity = false\n")  # two trainings, their nominal cells
TIMED = {"train_wall_s", "eval_wall_s"}  # what two runs of the same stage do not share


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def ray(*args: str, env: dict) -> None:
    done = subprocess.run([str(BIN / "ray"), *args], env=env, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, (done.stdout + done.stderr)[-2000:]


@pytest.fixture(scope="module")
def cluster():
    """A Ray head (1 CPU) and a worker node (1 CPU) on 127.0.0.1, with a token of their own; their address and
    the environment a driver needs to join them."""
    folder = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))  # Ray's socket paths must stay short
    (folder / "token").write_text(os.urandom(32).hex())
    env = {**os.environ, "RAY_AUTH_TOKEN_PATH": str(folder / "token"), "RAY_USAGE_STATS_ENABLED": "0"}
    address = f"127.0.0.1:{free_port()}"
    common = ("--num-cpus=1", "--disable-usage-stats", "--node-ip-address=127.0.0.1")
    try:
        ray("start", "--head", f"--port={address.split(':')[1]}", "--include-dashboard=false",
            f"--temp-dir={folder / 'ray'}", *common, env=env)  # fmt: skip
        ray("start", f"--address={address}", *common, env=env)
        yield address, env
    finally:
        subprocess.run([str(BIN / "ray"), "stop", "--force"], env=env, capture_output=True, timeout=120, check=False)
        shutil.rmtree(folder, ignore_errors=True)


def bench(*args, cwd, env=None, check=True) -> subprocess.CompletedProcess:
    done = subprocess.run([str(BIN / "force-adapter-bench"), *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900, check=False)  # fmt: skip
    if check:
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    return done


def cells(results: Path) -> dict[str, dict]:
    found = {}
    for path in sorted((results / "cells").glob("*.json")):
        cell = json.loads(path.read_text())
        found[path.name] = {key: value for key, value in cell.items() if key not in TIMED}
    return found


def kill_worker_of(train_dir: Path, deadline: float) -> float:
    """Once the training under ``train_dir`` has checkpointed step 2 of 4, freeze it and SIGKILL the Ray worker
    that runs its stage (as a dying node would); returns when."""
    while intact_checkpoint(train_dir) is None:  # every file of step 2's checkpoint written
        assert time.monotonic() < deadline, "the training never checkpointed step 2"
        time.sleep(0.005)
    train = _process_naming(f"--output_dir={train_dir}")
    os.kill(train, signal.SIGSTOP)  # no further step before its worker dies
    assert not (train_dir / "checkpoints" / "000004").exists(), "the training ended before it could be stopped"
    worker = int((Path("/proc") / str(train) / "stat").read_text().rpartition(")")[2].split()[1])  # its parent
    assert "ray::train/press_pump/none" in (Path("/proc") / str(worker) / "cmdline").read_text()  # the task
    os.kill(worker, signal.SIGKILL)
    return time.time()


def _process_naming(text: str) -> int:
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if text in (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode():
                    return int(proc.name)
            except OSError:
                continue
    raise AssertionError(f"no process names {text!r}")


def test_a_plan_on_a_ray_cluster_survives_a_killed_worker_and_gives_the_local_runs_cells(tmp_path, cluster):
    address, env = cluster
    (tmp_path / "tiny.toml").write_text(PLAN)
    with contextlib.chdir(tmp_path):  # the local run in this process: one interpreter's start-up less
        assert main(["run", "tiny.toml", "--output", "local"]) == 0
    # the recording, tokenizer and reference rows are the local run's: the cluster trains and evaluates
    copy_finished(tmp_path / "local", tmp_path / "ray", (*RECORDED, "results/references"))
    run = subprocess.Popen([str(BIN / "force-adapter-bench"), "run", "tiny.toml", "--output", "ray", "--executor",
                            "ray", "--address", address], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)  # fmt: skip
    killed = kill_worker_of(tmp_path / "ray" / "train" / "press_pump" / "none", time.monotonic() + 600)
    _, err = run.communicate(timeout=600)
    assert run.returncode == 2 and "train/press_pump/none did not finish on the cluster" in err, err[-2000:]
    assert not (tmp_path / "ray" / "stages" / "train__press_pump__none.json").exists()

    bench("run", "tiny.toml", "--output", "ray", "--executor", "ray", "--address", address, cwd=tmp_path, env=env)
    log = (tmp_path / "ray" / "logs" / "train__press_pump__none.log").read_text()
    assert "--resume=true" in log  # the rerun continued the killed training from its checkpoint
    assert cells(tmp_path / "ray" / "results") == cells(tmp_path / "local" / "results")
    assert len(cells(tmp_path / "local" / "results")) == 2
    # the two trainings ran at once, one on each node's CPU: the second began before the first was killed
    started = json.loads((tmp_path / "ray" / "stages" / "train__press_pump__fvlmoe.started").read_text())["started"]
    assert started < killed


def test_an_unreachable_cluster_or_an_address_without_ray_is_refused_at_once(tmp_path, cluster, capsys):
    address, _ = cluster
    (tmp_path / "tiny.toml").write_text(PLAN)
    start = time.monotonic()
    unreachable = ["run", str(tmp_path / "tiny.toml"), "--executor", "ray", "--address", f"127.0.0.1:{free_port()}"]
    assert main([*unreachable, "--output", str(tmp_path / "out")]) == 2  # in this process: it never reaches Ray
    assert "no Ray cluster answers at --address 127.0.0.1:" in capsys.readouterr().err
    assert time.monotonic() - start < 60
    assert main(["run", str(tmp_path / "tiny.toml"), "--address", address]) == 2  # refused before any start-up
    assert "--address names a Ray cluster: use it with --executor ray" in capsys.readouterr().err


def test_a_node_that_does_not_see_the_folders_is_refused_before_any_stage_runs(tmp_path, cluster):
    """Last in this file: it adds a third node to the cluster, which the fixture's end stops with the others."""
    address, env = cluster
    (tmp_path / "tiny.toml").write_text(PLAN)
    # A node whose view of the files (a mount namespace of its own) has an empty folder over this test's folder.
    hidden = f"mount -t tmpfs tmpfs {tmp_path} && exec {BIN / 'ray'} start --address={address} --num-cpus=1 " \
             "--node-ip-address=127.0.0.1 --disable-usage-stats"  # fmt: skip
    subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", hidden], env=env, check=True,
                   capture_output=True, timeout=120)  # fmt: skip
    done = bench("run", "tiny.toml", "--output", "out", "--executor", "ray", "--address", address, cwd=tmp_path,
                 env=env, check=False)  # fmt: skip
    assert done.returncode == 2, done.stderr[-2000:]
    assert f"{tmp_path / 'out'}, {tmp_path / 'out' / 'results'} not shared with every node" in done.stderr
    assert "1 of 3 nodes do not see it" in done.stderr
    assert not (tmp_path / "out" / "logs").exists()  # no stage started
