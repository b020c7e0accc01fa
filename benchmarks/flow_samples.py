"""What several flow-matching samples per prefix pass cost: a training step's time against ``flow_samples``.

    python benchmarks/flow_samples.py                       # the paper plan's pi0_force, its batch of 16
    python benchmarks/flow_samples.py --samples 1 2 4 8 --repeats 10
    python benchmarks/flow_samples.py --plan demo --samples 1 --fusion none   # LeRobot's own (joint) pass

The prefix (the VLM over both cameras and the prompt) runs once a step and the action expert once a
sample, so a sample beyond the first costs only the expert's share of a step. The policy is the
benchmark plan's (``--plan``, default ``paper``: its ``[train.policy]`` sizes, image size and batch
size) with random weights and FVLMoE (``--fusion``), on the simulator's inputs (two cameras, a 7-value state, a
6-axis force, 6-value actions). For each count it prints the median seconds of a training step
(forward, backward and an AdamW step, after one warm-up step) and the time per flow sample, as one
JSON document naming the machine, the threads and the sizes. With ``--fusion none`` and one sample the
policy keeps LeRobot's joint pass (prefix and suffix in one pass), the base the split pass is measured against.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch
from force_adapter_bench.machine import cpu_model, stack_versions
from force_adapter_bench.plan_file import load_plan
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot_env_forcesim.env import CAMERAS
from lerobot_env_forcesim.record import ACTION_NAMES, STATE_NAMES
from lerobot_policy_pi0_force import PI0ForceConfig
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy

from force_adapter import ForceAdapterConfig
from force_adapter_lerobot.force_aware_model import ForceAwareModel


def make_policy(plan, samples: int, fusion: str = "fvlmoe") -> PI0ForcePolicy:
    image = plan.image_size
    features = {
        f"observation.images.{camera}": PolicyFeature(FeatureType.VISUAL, (3, image, image)) for camera in CAMERAS
    }
    features |= {"observation.state": PolicyFeature(FeatureType.STATE, (len(STATE_NAMES),)),
                 "observation.force": PolicyFeature(FeatureType.ENV, (6,))}  # fmt: skip
    config = PI0ForceConfig(
        **plan.train.policy, device="cpu", input_features=features,
        output_features={"action": PolicyFeature(FeatureType.ACTION, (len(ACTION_NAMES),))},
        force_adapter=ForceAdapterConfig(fusion=fusion, flow_samples=samples),
    )  # fmt: skip
    torch.manual_seed(0)
    return PI0ForcePolicy(config).train()


def make_batch(policy: PI0ForcePolicy, batch_size: int) -> dict[str, torch.Tensor]:
    config, g = policy.config, torch.Generator().manual_seed(0)
    image = next(iter(config.image_features.values())).shape[-1]
    batch = {key: torch.rand(batch_size, 3, image, image, generator=g) for key in config.image_features}
    return batch | {
        "observation.state": torch.randn(batch_size, len(STATE_NAMES), generator=g),
        "observation.force": torch.randn(batch_size, 6, generator=g),
        "observation.language.tokens": torch.randint(0, config.vocab_size, (batch_size, config.tokenizer_max_length), generator=g),
        "observation.language.attention_mask": torch.ones(batch_size, config.tokenizer_max_length, dtype=torch.bool),
        "action": torch.randn(batch_size, config.chunk_size, len(ACTION_NAMES), generator=g),
    }  # fmt: skip


def step_seconds(policy: PI0ForcePolicy, batch: dict, repeats: int) -> list[float]:
    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-4)
    times = []
    for _ in range(repeats + 1):  # the first is a warm-up
        start = time.perf_counter()
        loss, _ = policy.forward(batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
        times.append(time.perf_counter() - start)
    return times[1:]


def is_split(policy: PI0ForcePolicy) -> bool:
    """Whether the policy's model runs the split pass (the force-aware model) rather than LeRobot's joint one."""
    return isinstance(policy.model, ForceAwareModel)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plan", default="paper", help="the benchmark plan whose policy and batch size are measured")
    parser.add_argument("--samples", type=int, nargs="+", default=[1, 2, 4, 8], help="flow_samples values")
    parser.add_argument("--repeats", type=int, default=10, help="timed steps per value, after a warm-up")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--fusion", default="fvlmoe", help="the force adapter's fusion (none: no adapter)")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    plan = load_plan(args.plan)
    rows = []
    for samples in args.samples:
        policy = make_policy(plan, samples, args.fusion)
        seconds = statistics.median(step_seconds(policy, make_batch(policy, plan.train.batch_size), args.repeats))
        rows.append({"flow_samples": samples, "split_pass": is_split(policy), "step_s": round(seconds, 4),
                     "per_sample_s": round(seconds / samples, 4)})  # fmt: skip
    one = rows[0]["step_s"] if rows[0]["flow_samples"] == 1 else None
    for row in rows:
        row["step_vs_one_sample"] = round(row["step_s"] / one, 3) if one else None
    print(json.dumps({
        "benchmark": "flow_samples", "plan": plan.name, "fusion": args.fusion,
        "batch_size": plan.train.batch_size,
        "image_size": plan.image_size, "policy": plan.train.policy,
        "parameters": sum(p.numel() for p in policy.parameters()), "threads": args.threads,
        "repeats": args.repeats, "machine": cpu_model(), "software": stack_versions(), "rows": rows,
    }, indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
