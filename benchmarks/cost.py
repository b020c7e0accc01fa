"""What the force adapter costs a host (pi0, pi05, SmolVLA): parameters, FLOPs, CPU wall-clock and memory, CUDA latency.

Prints one JSON document for ``--host`` (default pi0):
- ``full_size``: the host's default full model (pi0 / pi05: gemma_2b + gemma_300m; SmolVLA:
  SmolVLM2-500M cut to 16 layers, from `SizedSmolVLAConfig`'s defaults), 3 cameras at 224 px
  (SmolVLA: 512 px), 48 prompt tokens, chunk 50, 10 denoising steps, built on the meta device (no
  memory; SmolVLA on the CPU, as its vision tower needs real tensors), FLOPs counted with
  `torch.utils.flop_counter`. Routing is data-dependent and cannot run on the meta device; top-k
  routing without dropping sends every token through exactly k experts, so the experts' FLOPs are
  counted as one expert over tokens * k (see `_moe_counted_by_token_count`).
- ``medium_size`` (pi0, pi05): the full model's 18 layers and 8 heads at a quarter of its widths, 2 cameras,
  on the CPU (SmolVLA: its 16 kept layers at a quarter of its widths, 2 cameras at 256 px): median wall-clock of one action chunk and one training step, wrapped / base (runs
  interleaved in one process), and the peak resident memory of a process per variant.
- ``full_size.other_fusions``: the same figures for the ablations' force tokens
  (``linear_before_vlm``, ``moe_before_vlm``, ``concat_after_vlm``) and for FVLMoE with a history of
  4 readings and with the future-force head, over the base's.
- ``cuda_bf16``: on a GPU only, full size in bf16 with random weights: ms per action chunk.

    python benchmarks/cost.py [--host pi0|pi05|smolvla] [--repeats 5] [--threads 1] [--skip-medium]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.pi0.configuration_pi0 import PI0Config
from lerobot.policies.pi0.modeling_pi0 import PI0Policy
from lerobot.policies.pi05.configuration_pi05 import PI05Config
from lerobot.policies.pi05.modeling_pi05 import PI05Policy
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Config, SizedPI0Policy
from lerobot_policy_pi05_force.sized_pi05 import SizedPI05Config, SizedPI05Policy
from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAConfig, SizedSmolVLAPolicy
from torch.utils.flop_counter import FlopCounterMode

from force_adapter import ForceAdapterConfig, FVLMoE, unwrap_policy, wrap_policy
from force_adapter.fusions import fusions_where
from force_adapter.moe import MoEOutput, SparseMoE

STATE_DIM = ACTION_DIM = 7
PROMPT = 48
PALIGEMMA_MEDIUM = {
    "vlm_width": 512, "vlm_mlp_dim": 4096, "expert_width": 256, "expert_mlp_dim": 1024, "head_dim": 64,
    "vision_width": 288, "vision_mlp_dim": 1076, "vision_heads": 16,
}  # fmt: skip
SMOLVLA_MEDIUM = {
    "vlm_width": 240, "vlm_mlp_dim": 640, "vlm_heads": 15, "vlm_kv_heads": 5, "head_dim": 16, "vision_width": 192,
    "vision_mlp_dim": 768, "vision_heads": 12, "vision_image_size": 256, "resize_imgs_with_padding": (256, 256),
}  # fmt: skip


def features(cameras: int, image: int) -> dict:
    feats = {f"observation.images.cam{i}": PolicyFeature(FeatureType.VISUAL, (3, image, image)) for i in range(cameras)}
    return {
        "input_features": feats | {"observation.state": PolicyFeature(FeatureType.STATE, (STATE_DIM,))},
        "output_features": {"action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,))},
    }


def make_batch(config, image: int, batch_size: int = 1) -> dict:
    batch = {k: torch.rand(batch_size, 3, image, image) for k in config.image_features}
    length = config.tokenizer_max_length
    return batch | {
        "observation.state": torch.randn(batch_size, STATE_DIM),
        "observation.force": torch.randn(batch_size, 6),
        "observation.language.tokens": torch.randint(0, 1000, (batch_size, length)),
        "observation.language.attention_mask": torch.ones(batch_size, length, dtype=torch.bool),
        "action": torch.randn(batch_size, config.chunk_size, ACTION_DIM),
    }


def count_params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


@contextlib.contextmanager
def _moe_counted_by_token_count() -> Iterator[None]:
    """Stand-in for `SparseMoE.forward` with the same matmul FLOPs: the router, then one expert over t*k tokens."""

    def forward(self: SparseMoE, x: torch.Tensor, valid: torch.Tensor | None = None) -> MoEOutput:
        self.router(x)
        y = self.experts[0](x.repeat_interleave(self.top_k, dim=0)).view(x.shape[0], self.top_k, -1).sum(1)
        zero = x.new_zeros(())
        return MoEOutput(y, zero, zero, None)

    original = SparseMoE.forward
    SparseMoE.forward = forward
    try:
        yield
    finally:
        SparseMoE.forward = original


def flops(fn: Callable[[], object]) -> int:
    with _moe_counted_by_token_count(), FlopCounterMode(display=False) as counter:
        fn()
    return counter.get_total_flops()


@dataclass(frozen=True)
class Host:
    """How to build a host's full and medium models and call its inner model (the meta device allows
    no policy-level call: LeRobot's ``forward`` reads ``.item()``)."""

    full: Callable[[], tuple[PreTrainedPolicy, dict]]  # on ``full_device``
    medium: Callable[[], tuple[PreTrainedPolicy, dict]]  # on the CPU
    inputs: Callable[[PreTrainedPolicy, dict], tuple]  # the model's observation arguments
    full_config: str
    medium_config: str
    full_device: str = "meta"  # SmolVLM's vision tower needs real tensors (its masks call .item()): the CPU


def _paligemma_inputs(policy, batch: dict, state: bool) -> tuple:
    images, img_masks = policy._preprocess_images(batch)
    tokens, masks = batch["observation.language.tokens"], batch["observation.language.attention_mask"]
    return (
        (images, img_masks, tokens, masks, policy.prepare_state(batch)) if state else (images, img_masks, tokens, masks)
    )


def _smolvla_inputs(policy, batch: dict) -> tuple:
    images, img_masks = policy.prepare_images(batch)
    tokens, masks = batch["observation.language.tokens"], batch["observation.language.attention_mask"]
    return images, img_masks, tokens, masks, policy.prepare_state(batch)


def _full(config_class, policy_class, image: int, device: str = "meta") -> tuple[PreTrainedPolicy, dict]:
    config = config_class(device="cpu", **features(cameras=3, image=image))
    config.device = device  # LeRobot's validation knows no meta device; the policy is only counted
    torch.manual_seed(0)
    with torch.device(device):
        return policy_class(config), make_batch(config, image)


def _on_cpu(config_class, policy_class, image: int, **fields) -> tuple[PreTrainedPolicy, dict]:
    torch.manual_seed(0)
    config = config_class(device="cpu", **fields, **features(cameras=2, image=image))
    return policy_class(config), make_batch(config, image)


PALIGEMMA_FULL = "gemma_2b + gemma_300m, SigLIP-so400m, 3 cameras x 224 px, chunk 50, 10 denoising steps, batch 1"
PALIGEMMA_MEDIUM_TEXT = (
    "18 layers, 8 heads, quarter widths (VLM 512, expert 256, SigLIP 288 x 27 layers), 2 cameras x 224 px"
)
HOSTS = {
    "pi0": Host(
        lambda: _full(PI0Config, PI0Policy, 224),
        lambda: _on_cpu(SizedPI0Config, SizedPI0Policy, 224, **PALIGEMMA_MEDIUM),
        lambda policy, batch: _paligemma_inputs(policy, batch, state=True),
        f"PI0Config() defaults: {PALIGEMMA_FULL}, {PROMPT} prompt tokens",
        f"{PALIGEMMA_MEDIUM_TEXT}, {PROMPT} prompt tokens",
    ),
    "pi05": Host(
        lambda: _full(PI05Config, PI05Policy, 224),
        lambda: _on_cpu(SizedPI05Config, SizedPI05Policy, 224, **PALIGEMMA_MEDIUM),
        lambda policy, batch: _paligemma_inputs(policy, batch, state=False),
        f"PI05Config() defaults: {PALIGEMMA_FULL}, 200 prompt tokens (pi05's tokenizer_max_length)",
        f"{PALIGEMMA_MEDIUM_TEXT}, 200 prompt tokens",
    ),
    "smolvla": Host(
        lambda: _full(SizedSmolVLAConfig, SizedSmolVLAPolicy, 512, "cpu"),
        lambda: _on_cpu(SizedSmolVLAConfig, SizedSmolVLAPolicy, 256, **SMOLVLA_MEDIUM),
        _smolvla_inputs,
        "SizedSmolVLAConfig() defaults (SmolVLM2-500M's sizes, 16 of 32 layers kept, expert 0.75 wide), "
        f"3 cameras x 512 px, {PROMPT} prompt tokens, chunk 50, 10 denoising steps, batch 1",
        "16 layers, 15 heads, quarter widths (VLM 240, vision 192 x 12 layers at 256 px), 2 cameras",
        full_device="cpu",
    ),
}


def chunk_and_train_flops(host: Host, policy: PreTrainedPolicy, batch: dict) -> tuple[int, int]:
    """FLOPs of one action chunk and of one training step (forward + backward), at the model level."""
    inputs = host.inputs(policy, batch)
    actions = policy.prepare_action(batch)
    force_input = getattr(policy.model, "force_input", None)
    context = force_input(batch["observation.force"]) if force_input else contextlib.nullcontext()
    noise = torch.randn(actions.shape)
    time_ = torch.full((actions.shape[0],), 0.5)
    with context:
        chunk = flops(lambda: policy.model.sample_actions(*inputs))
        train = flops(lambda: policy.model.forward(*inputs, actions, noise, time_).mean().backward())
    return chunk, train


def full_size(host: Host) -> dict:
    base, batch = host.full()
    steps = base.config.num_steps if hasattr(base.config, "num_steps") else base.config.num_inference_steps
    with torch.device(host.full_device):
        base_chunk, base_train = chunk_and_train_flops(host, base, batch)
        wrapped = wrap_policy(base, ForceAdapterConfig())
        adapter = wrapped.model.force_adapter
        seen = {}
        hook = adapter.register_forward_pre_hook(lambda module, args: seen.setdefault("args", args))
        chunk, train = chunk_and_train_flops(host, wrapped, batch)
        hook.remove()
        wrapped.model.force_adapter_config = replace(wrapped.force_adapter_config, vlm_gradient=True)
        _, train_vlm_gradient = chunk_and_train_flops(host, wrapped, batch)
        once = flops(lambda: adapter(*seen["args"]))
        adapter_train = flops(lambda: adapter(*seen["args"]).guidance.sum().backward())
        # The released code: the block over every token (horizon = all of them), at every denoising step.
        prefix_tokens = seen["args"][0].shape[1]
        release_config = replace(wrapped.force_adapter_config, horizon=prefix_tokens + 1)
        release_once = flops(lambda: FVLMoE(release_config)(*seen["args"]))
        unwrap_policy(wrapped)
        others = {
            name: variant_cost(host, base, batch, options, base_chunk, base_train) for name, options in VARIANTS.items()
        }
    return {
        "config": f"{host.full_config}, {host.full_device} device",
        "prefix_tokens": prefix_tokens,
        "base_params": count_params(base.model) - count_params(adapter),
        "adapter_params": count_params(adapter),
        "adapter_params_fraction": count_params(adapter) / (count_params(base.model) - count_params(adapter)),
        "base_flops_per_chunk": base_chunk,
        "wrapped_flops_per_chunk": chunk,
        "adapter_flops_per_chunk_fraction": (chunk - base_chunk) / base_chunk,
        "base_flops_per_train_step": base_train,
        "wrapped_flops_per_train_step": train,
        "adapter_flops_per_train_step_fraction": (train - base_train) / base_train,
        "adapter_flops_per_train_step_fraction_vlm_gradient_on": (train_vlm_gradient - base_train) / base_train,
        "vlm_gradient_note": "vlm_gradient=True adds the backward of the VLM's last layer over the prefix, "
        "which the base skips because it discards that layer's output",
        "adapter_module_flops_per_train_step_fraction": adapter_train / base_train,
        "adapter_flops_once": once,
        "release_habit_flops_per_chunk": steps * release_once,
        "release_habit_flops_per_chunk_fraction": steps * release_once / base_chunk,
        "release_habit_note": f"FVLMoE over all {prefix_tokens + 1} tokens, recomputed at each of {steps} steps",
        "other_fusions": others,
        "other_fusions_note": "the ablations' force token lengthens the prefix (*_before_vlm: the VLM and every "
        "suffix token's attention see one more token) or the suffix (concat_after_vlm: one more expert token "
        f"at each denoising step); the prefix has {prefix_tokens} tokens. state_concat costs what the base "
        "does: the force fills columns of the padded state the base projects anyway",
    }


# The other adapters, as ForceAdapterConfig options (state_concat: the same FLOPs as the base, as the
# padded state is as wide).
VARIANTS = {fusion: {"fusion": fusion} for fusion in fusions_where(lambda f: f.adds_token)} | {
    "fvlmoe_history_4": {"force_history": 4},
    "fvlmoe_future_force": {"future_force_coef": 0.1},
}


def variant_cost(
    host: Host, base: PreTrainedPolicy, batch: dict, options: dict, base_chunk: int, base_train: int
) -> dict:
    """An adapter's parameters and FLOPs over the base's (``base`` is wrapped, measured and unwrapped)."""
    config = ForceAdapterConfig(**options)
    if config.force_history > 1:  # the model then takes the window [b, K, 6]
        window = batch["observation.force"][:, None].expand(-1, config.force_history, -1)
        batch = {**batch, "observation.force": window}
    wrapped = wrap_policy(base, config)
    try:
        module = getattr(wrapped.model, "force_adapter", None)
        chunk, train = chunk_and_train_flops(host, wrapped, batch)
    finally:
        unwrap_policy(wrapped)
    return {
        "adapter_params": count_params(module) if module is not None else 0,
        "flops_per_chunk_fraction": (chunk - base_chunk) / base_chunk,
        "flops_per_train_step_fraction": (train - base_train) / base_train,
    }


def medium_policy(host: Host, variant: str) -> tuple[PreTrainedPolicy, dict]:
    """'base', 'wrapped' (default config) or 'wrapped_vlm_gradient' (vlm_gradient=True)."""
    policy, batch = host.medium()
    if variant != "base":
        wrap_policy(policy, ForceAdapterConfig(zero_init_output=False, vlm_gradient=variant == "wrapped_vlm_gradient"))
    return policy, batch


def chunk(policy: PreTrainedPolicy, batch: dict) -> None:
    policy.eval()
    policy.predict_action_chunk(batch)


def train_step(policy: PreTrainedPolicy, batch: dict) -> None:
    policy.train()
    loss, _ = policy.forward(batch)
    loss.backward()
    policy.zero_grad(set_to_none=True)


def interleaved_medians(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median seconds of each function, run in turn (ABAB...) after one warm-up, so drift hits all alike."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for fn in fns.values():
        fn()
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: statistics.median(t) for name, t in times.items()}


def medium_memory_worker(host: Host, variant: str) -> dict:
    """Peak resident memory of a process that builds one variant and runs a chunk and a training step."""
    policy, batch = medium_policy(host, variant)
    chunk(policy, batch)
    train_step(policy, batch)
    return {"params": count_params(policy), "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def medium_size(name: str, repeats: int, threads: int) -> dict:
    host = HOSTS[name]
    memory = {}
    for variant in ("base", "wrapped"):
        command = [sys.executable, __file__, "--host", name, "--memory-worker", variant, "--threads", str(threads)]
        memory[variant] = json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
    base, batch = medium_policy(host, "base")
    wrapped, _ = medium_policy(host, "wrapped")
    wrapped_vlm_gradient, _ = medium_policy(host, "wrapped_vlm_gradient")
    times = interleaved_medians(
        {
            "base_chunk_s": lambda: chunk(base, batch),
            "wrapped_chunk_s": lambda: chunk(wrapped, batch),
            "base_train_step_s": lambda: train_step(base, batch),
            "wrapped_train_step_s": lambda: train_step(wrapped, batch),
            "wrapped_vlm_gradient_train_step_s": lambda: train_step(wrapped_vlm_gradient, batch),
        },
        repeats,
    )
    return {
        "config": f"{host.medium_config}, chunk 50, 10 steps, batch 1, fp32, {threads} thread(s); "
        f"times: median of {repeats} interleaved runs after 1 warm-up; memory: peak RSS of a process "
        "building one variant and running one chunk and one training step",
        **times,
        "chunk_wrapped_over_base": times["wrapped_chunk_s"] / times["base_chunk_s"],
        "train_step_wrapped_over_base": times["wrapped_train_step_s"] / times["base_train_step_s"],
        "train_step_wrapped_vlm_gradient_over_base": times["wrapped_vlm_gradient_train_step_s"]
        / times["base_train_step_s"],
        "memory": memory,
    }


def cuda_bf16(repeats: int) -> dict:
    config = PI0Config(device="cuda", dtype=torch.bfloat16, **features(cameras=3, image=224))
    with torch.device("cuda"):
        policy = PI0Policy(config)
    batch = {k: v.cuda() for k, v in make_batch(config, 224).items()}

    def timed_chunk() -> float:
        torch.cuda.synchronize()
        start = time.perf_counter()
        policy.predict_action_chunk(batch)
        torch.cuda.synchronize()
        return (time.perf_counter() - start) * 1e3

    def median_ms() -> float:
        for _ in range(3):
            timed_chunk()
        return statistics.median(timed_chunk() for _ in range(repeats))

    base_ms = median_ms()
    wrap_policy(policy, ForceAdapterConfig(zero_init_output=False))
    wrapped_ms = median_ms()
    return {
        "device": torch.cuda.get_device_name(),
        "config": f"PI0Config() defaults in bf16, random weights, batch 1, median of {repeats} after 3 warm-ups",
        "base_ms_per_chunk": base_ms,
        "wrapped_ms_per_chunk": wrapped_ms,
        "wrapped_over_base": wrapped_ms / base_ms,
        "peak_memory_gb": torch.cuda.max_memory_allocated() / 2**30,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", choices=sorted(HOSTS), default="pi0")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--skip-medium", action="store_true")
    parser.add_argument("--skip-full-size", action="store_true", help="only the medium-size CPU timings")
    parser.add_argument("--memory-worker", choices=["base", "wrapped"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.memory_worker:
        print(json.dumps(medium_memory_worker(HOSTS[args.host], args.memory_worker)))
        return
    report = {
        "host": args.host,
        "hardware": {"machine": platform.machine(), "processor": platform.processor(), "torch_threads": args.threads},
        "torch": torch.__version__,
    }
    if not args.skip_full_size:
        report["full_size"] = full_size(HOSTS[args.host])
    if not args.skip_medium:
        report["medium_size"] = medium_size(args.host, args.repeats, args.threads)
    if torch.cuda.is_available() and args.host == "pi0":
        report["cuda_bf16"] = cuda_bf16(args.repeats * 4)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
