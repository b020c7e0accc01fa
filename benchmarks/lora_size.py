"""Trainable parameters and checkpoint size of the default LoRA + force-adapter set-up at full size.

Builds `PI0ForcePolicy(PI0ForceConfig())` (full pi0: gemma_2b + gemma_300m + SigLIP, FVLMoE with
the paper's defaults) on the meta device, adds LoRA with `force_adapter.lora.apply_lora` (rank 16,
as ``lerobot-train --peft.method_type=LORA`` by default; the host's default targets: both Gemmas'
attention projections and pi0's state/action/time projections), and counts what would train and
what `save_lora` / a LeRobot PEFT checkpoint would hold, against full fine-tuning of pi0.

    python benchmarks/lora_size.py [--r 16]
"""

from __future__ import annotations

import argparse
import json

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot_policy_pi0_force.configuration_pi0_force import PI0ForceConfig
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy
from peft import get_peft_model_state_dict

from force_adapter.lora import apply_lora


def numel(tensors) -> int:
    return sum(t.numel() for t in tensors)


def nbytes(tensors) -> int:
    return sum(t.numel() * t.element_size() for t in tensors)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--r", type=int, default=16, help="LoRA rank")
    args = parser.parse_args()
    features = {f"observation.images.cam{i}": PolicyFeature(FeatureType.VISUAL, (3, 224, 224)) for i in range(3)}
    features |= {
        "observation.state": PolicyFeature(FeatureType.STATE, (14,)),
        "observation.force": PolicyFeature(FeatureType.STATE, (6,)),
    }
    config = PI0ForceConfig(
        device="cpu", input_features=features, output_features={"action": PolicyFeature(FeatureType.ACTION, (14,))}
    )
    config.device = "meta"  # LeRobot's validation knows no meta device; the policy is only counted
    with torch.device("meta"):
        policy = PI0ForcePolicy(config)
        base_params = [p for name, p in policy.named_parameters() if ".force_adapter." not in name]
        adapter_params = list(policy.model.force_adapter.parameters())
        model = apply_lora(policy, r=args.r)
        trainable = [p for p in model.parameters() if p.requires_grad]
        saved = get_peft_model_state_dict(model, save_embedding_layers=False)
    lora = [t for k, t in saved.items() if ".lora_" in k]
    report = {
        "config": "PI0ForceConfig() defaults (full pi0, FVLMoE paper defaults), meta device, fp32",
        "lora_rank": args.r,
        "lora_targets": model.peft_config["default"].target_modules,
        "full_pi0": {"parameters": numel(base_params), "checkpoint_bytes_fp32": nbytes(base_params)},
        "lora_plus_adapter": {
            "trainable_parameters": numel(trainable),
            "lora_parameters": numel(lora),
            "adapter_parameters": numel(adapter_params),
            "checkpoint_bytes_fp32": nbytes(saved.values()),
            "trainable_fraction_of_pi0": round(numel(trainable) / numel(base_params), 5),
            "checkpoint_fraction_of_pi0": round(nbytes(saved.values()) / nbytes(base_params), 5),
        },
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
