"""Running LeRobot's (and our) console scripts as a user would: a subprocess with the helpers importable."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
from contextlib import suppress
from pathlib import Path

import torch

BIN = Path(sys.executable).parent
HELPERS = Path(__file__).parent


def run(args: list[str], cwd: Path, expect_ok: bool = True, timeout_s: float = 600) -> str:
    """Run ``args`` (one thread, ``force_test_env`` discoverable); its output, or AssertionError naming the failure.

    A run still going after ``timeout_s`` is stopped with SIGABRT, all its processes together, so that
    each Python process among them prints where it was stuck (faulthandler) into the error.
    """
    path = f"{HELPERS}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": path, "PYTHONFAULTHANDLER": "1"}
    process = subprocess.Popen(
        args, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    try:
        log, _ = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _signal_group(process.pid, signal.SIGABRT)
        try:
            log, _ = process.communicate(timeout=30)
        finally:
            _signal_group(process.pid, signal.SIGKILL)  # whatever outlived its SIGABRT
        raise AssertionError(f"{' '.join(args[:3])} still ran after {timeout_s} s; its stacks:\n{log[-8000:]}")
    if expect_ok and process.returncode != 0:
        raise AssertionError(f"{' '.join(args[:3])} failed ({process.returncode}):\n{log[-4000:]}")
    if not expect_ok and process.returncode == 0:
        raise AssertionError(f"{' '.join(args[:3])} unexpectedly succeeded")
    return log


def _signal_group(group: int, signum: int) -> None:
    with suppress(ProcessLookupError):  # every process of the group has ended
        os.killpg(group, signum)


def assert_resumes_exactly(output: Path, root: Path, resume_from: int = 2, end: int = 4) -> str:
    """Resume ``output``'s run from its ``resume_from`` checkpoint in a copy, as a run killed before its next
    checkpoint is; its ``end`` weights must equal the uninterrupted run's bit for bit. Returns the resumed
    run's log."""
    from safetensors.torch import load_file

    resumed = root / f"{output.name}_resumed"
    shutil.copytree(output, resumed, symlinks=True)
    for later in (p for p in (resumed / "checkpoints").iterdir() if p.name.isdigit() and int(p.name) > resume_from):
        shutil.rmtree(later)
    (resumed / "checkpoints" / "last").unlink()
    config = resumed / "checkpoints" / f"{resume_from:06d}" / "pretrained_model" / "train_config.json"
    log = run([str(BIN / "lerobot-train"), f"--config_path={config}", "--resume=true", f"--output_dir={resumed}"], root)
    weights = Path("checkpoints") / f"{end:06d}" / "pretrained_model" / "model.safetensors"
    uninterrupted, continued = load_file(output / weights), load_file(resumed / weights)
    assert uninterrupted.keys() == continued.keys()
    different = [key for key, value in uninterrupted.items() if not torch.equal(value, continued[key])]
    assert not different, different[:5]
    return log


def host_assets(root: Path, kind: str) -> dict:
    """What a host's CLI tests share, under ``root``: the local tokenizer installed, one tiny force dataset
    (``dataset``) and a tiny random ``kind`` checkpoint saved with its own processors (its folder under the
    key ``kind``, the policy itself under ``base``)."""
    from offline_assets import install_tokenizer, make_force_dataset, save_tiny_base

    install_tokenizer()
    dataset = make_force_dataset(root / "dataset")
    base = save_tiny_base(root / kind, dataset, kind)
    return {"root": root, "dataset": root / "dataset", kind: root / kind, "base": base}


def train_argv(kind: str, base: Path, dataset: Path, output: Path, *extra: str) -> list[str]:
    """``lerobot-train`` of the tiny ``<kind>_force`` from the base checkpoint ``base``: 4 steps of batch 2,
    a checkpoint every 2 (so a run can be resumed from step 2), logged every step."""
    from offline_assets import cli_size_args

    return [
        str(BIN / "lerobot-train"), f"--policy.type={kind}_force", *cli_size_args(kind),
        f"--policy.pretrained_path={base}", "--policy.push_to_hub=false",
        "--dataset.repo_id=local/force_tiny", f"--dataset.root={dataset}",
        "--batch_size=2", "--steps=4", "--save_freq=2", "--log_freq=1", "--num_workers=0", "--seed=3",
        "--trackio.enable=false", f"--output_dir={output}", *extra,
    ]  # fmt: skip


def eval_on_force_test_env(checkpoint: Path, output: Path, cwd: Path, episodes: int = 1) -> tuple[dict, str]:
    """``lerobot-eval`` of ``checkpoint`` on the test env with a force (``force_test_env``), one episode a
    batch: its ``eval_info.json`` and its log."""
    log = run([
        str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", "--env.type=force_test",
        "--env.discover_packages_path=force_test_env", f"--eval.n_episodes={episodes}", "--eval.batch_size=1",
        "--policy.device=cpu", f"--output_dir={output}",
    ], cwd)  # fmt: skip
    return json.loads((output / "eval_info.json").read_text()), log


def free_port() -> int:
    """A loopback port free now, so that runs going on at once (pytest's workers) never share one."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def accelerate_launch(train: list[str], cwd: Path) -> str:
    """``train`` (a ``lerobot-train`` argv) as two CPU processes under ``accelerate launch``: its log.
    The ranks run LeRobot's training through ``ddp_train``, which spares them a teardown deadlock."""
    launch = [str(BIN / "accelerate"), "launch", "--multi_gpu", "--num_processes=2", "--num_machines=1",
              f"--main_process_port={free_port()}", "--mixed_precision=no", "--dynamo_backend=no",
              "-m", "ddp_train", *train[1:]]  # fmt: skip
    return run(launch, cwd)
