"""Latency of a host's policy with and without the force adapter, eager and compiled, side by side.

    python benchmarks/latency.py --device cuda --dtype bfloat16            # full-size pi0 on a GPU
    python benchmarks/latency.py --host pi05 --device cuda --dtype bfloat16 --compile-mode reduce-overhead
    python benchmarks/latency.py --size tiny --device cpu --repeats 2      # starts anywhere (CI runs it)

Prints one JSON document. The policies have random weights: LeRobot's own pi0 / pi05 config
defaults at ``--size full`` (gemma_2b + gemma_300m, SigLIP-so400m, 3 cameras at 224 px, chunk 50,
10 denoising steps; SmolVLA: `SizedSmolVLAConfig`'s defaults), the test suite's tiny models at
``--size tiny``. For each of base (LeRobot's policy), wrapped (`wrap_policy`, default adapter) and
each of eager and compiled (``compile_model=True`` in the config, LeRobot's own switch, with
``--compile-mode``), it gives the median ms per action chunk (``predict_action_chunk``, after
warm-up calls that also compile) and the time the first calls took; for the eager policies the
median ms of a training step (forward and backward) and, on CUDA, the peak memory allocated. The
variants run in one process, in turn, so that the ratios compare like with like.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable

import torch
from cost import features, make_batch  # this folder's script: the full-size inputs it measures too
from force_adapter_bench.machine import cpu_model, stack_versions

from force_adapter import ForceAdapterConfig, wrap_policy

DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16}


def full_policy(host: str, device: str, dtype: torch.dtype, compiled: bool, mode: str):
    """A full-size host policy with random weights on ``device``, and a batch for it (`cost.py`'s
    cameras, state and prompt)."""
    if host == "pi0":
        from lerobot.policies.pi0.configuration_pi0 import PI0Config as Config
        from lerobot.policies.pi0.modeling_pi0 import PI0Policy as Policy
    elif host == "pi05":
        from lerobot.policies.pi05.configuration_pi05 import PI05Config as Config
        from lerobot.policies.pi05.modeling_pi05 import PI05Policy as Policy
    else:
        from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAConfig as Config
        from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAPolicy as Policy
    image = 512 if host == "smolvla" else 224
    config = Config(
        device=device, dtype=dtype, compile_model=compiled, compile_mode=mode, **features(cameras=3, image=image)
    )
    torch.manual_seed(0)
    with torch.device(device):
        policy = Policy(config)
    return policy, make_batch(config, image)


def tiny_policy(host: str, device: str, dtype: torch.dtype, compiled: bool, mode: str):
    """The test suite's tiny host policy (random weights), and its batch."""
    from force_adapter_lerobot.testing import tiny_batch

    if host == "pi0":
        from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy as Policy
        from lerobot_policy_pi0_force.testing import tiny_config
    elif host == "pi05":
        from lerobot_policy_pi05_force.sized_pi05 import SizedPI05Policy as Policy
        from lerobot_policy_pi05_force.testing import tiny_config
    else:
        from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAPolicy as Policy
        from lerobot_policy_smolvla_force.testing import tiny_config
    torch.manual_seed(0)
    config = tiny_config(device=device, dtype=dtype, compile_model=compiled, compile_mode=mode)
    with torch.device(device):
        policy = Policy(config)
    batch = tiny_batch(batch_size=1)
    batch.pop("observation.force")
    return policy, batch


def median_ms(fn: Callable[[], object], device: str, warmup: int, repeats: int) -> tuple[float, float]:
    """(median ms of ``repeats`` calls, seconds the ``warmup`` first calls took, compilation included)."""

    def timed() -> float:
        if device == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        fn()
        if device == "cuda":
            torch.cuda.synchronize()
        return time.perf_counter() - start

    first = sum(timed() for _ in range(warmup))
    return 1e3 * statistics.median(timed() for _ in range(repeats)), first


def measure(args: argparse.Namespace, wrapped: bool, compiled: bool) -> dict:
    build = full_policy if args.size == "full" else tiny_policy
    policy, batch = build(args.host, args.device, DTYPES[args.dtype], compiled, args.compile_mode)
    if wrapped:
        wrap_policy(policy, ForceAdapterConfig(zero_init_output=False))
    batch = {key: value.to(args.device) for key, value in batch.items()}
    batch["observation.force"] = torch.randn(1, 6, device=args.device)
    batch = {key: value.expand(args.batch, *value.shape[1:]).contiguous() for key, value in batch.items()}
    if args.device == "cuda":
        torch.cuda.reset_peak_memory_stats()

    def chunk() -> None:
        policy.eval()
        with torch.no_grad():
            policy.predict_action_chunk(batch)

    chunk_ms, first_s = median_ms(chunk, args.device, args.warmup, args.repeats)
    result = {"chunk_ms": chunk_ms, "first_calls_s": first_s}
    if not compiled:

        def train_step() -> None:
            policy.train()
            loss, _ = policy.forward(batch)
            loss.backward()
            policy.zero_grad(set_to_none=True)

        result["train_step_ms"] = median_ms(train_step, args.device, 1, args.repeats)[0]
    if args.device == "cuda":
        result["peak_memory_gb"] = torch.cuda.max_memory_allocated() / 2**30
    return result  # the policy goes with this frame, before the next variant is built


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--host", choices=["pi0", "pi05", "smolvla"], default="pi0")
    parser.add_argument("--size", choices=["full", "tiny"], default="full")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--dtype", choices=sorted(DTYPES), default="bfloat16")
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--compile-mode", default="default", help="torch.compile mode (default, reduce-overhead, ...)")
    parser.add_argument("--no-compile", action="store_true", help="eager only")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=3, help="calls before timing (the first ones compile)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads on the CPU")
    args = parser.parse_args()
    if args.batch < 1 or args.repeats < 1 or args.warmup < 1:
        parser.error("--batch, --repeats and --warmup must be >= 1")
    torch.set_num_threads(args.threads)
    modes = [False] if args.no_compile else [False, True]
    runs = {
        f"{'wrapped' if w else 'base'}_{'compiled' if c else 'eager'}": (w, c) for c in modes for w in (False, True)
    }
    results = {name: measure(args, wrapped, compiled) for name, (wrapped, compiled) in runs.items()}
    report = {
        "host": args.host, "size": args.size, "device": args.device,
        "card": torch.cuda.get_device_name() if args.device == "cuda" else cpu_model(),
        "cpu_cores": os.cpu_count(), "torch_threads": args.threads, "dtype": args.dtype, "batch": args.batch,
        "compile_mode": None if args.no_compile else args.compile_mode, "repeats": args.repeats, "warmup": args.warmup,
        "versions": stack_versions(),
        "runs": results,
        "wrapped_minus_base_eager_ms": results["wrapped_eager"]["chunk_ms"] - results["base_eager"]["chunk_ms"],
    }  # fmt: skip
    if not args.no_compile:
        compiled = results["wrapped_compiled"]["chunk_ms"]
        report["wrapped_minus_base_compiled_ms"] = compiled - results["base_compiled"]["chunk_ms"]
        report["wrapped_compiled_over_base_eager"] = compiled / results["base_eager"]["chunk_ms"]
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
