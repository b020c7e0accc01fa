"""Train a small pi0 with and without the force adapter on a task that only force can solve.

The synthetic task: images, prompt and state are random and carry no information; the target
action chunk is a fixed function of the 6-D force reading. A plain pi0 cannot see the force, so
its flow-matching loss stays high; the wrapped pi0 reads it through FVLMoE.

    python examples/train_force_synthetic.py --steps 300
"""

from __future__ import annotations

import argparse
import json

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Config, SizedPI0Policy

from force_adapter import ForceAdapterConfig, wrap_policy

STATE_DIM, ACTION_DIM, CHUNK, PROMPT_LEN, IMAGE = 7, 7, 8, 12, 56


def small_pi0(seed: int = 0) -> SizedPI0Policy:
    """A 2-layer pi0 (VLM width 64, expert width 32, SigLIP width 32, 56 px images)."""
    torch.manual_seed(seed)
    config = SizedPI0Config.tiny(
        chunk_size=CHUNK,
        n_action_steps=CHUNK,
        tokenizer_max_length=PROMPT_LEN,
        max_state_dim=16,
        max_action_dim=16,
        device="cpu",
        input_features={
            "observation.images.front": PolicyFeature(FeatureType.VISUAL, (3, IMAGE, IMAGE)),
            "observation.state": PolicyFeature(FeatureType.STATE, (STATE_DIM,)),
        },
        output_features={"action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,))},
    )
    return SizedPI0Policy(config)


def force_task_batch(batch_size: int, generator: torch.Generator, force: torch.Tensor | None = None) -> dict:
    """A batch whose target action chunk [b, CHUNK, ACTION_DIM] depends only on the force [b, 6]."""
    if force is None:
        force = torch.randn(batch_size, 6, generator=generator)
    mixing = torch.linspace(-1.0, 1.0, 6 * ACTION_DIM).reshape(6, ACTION_DIM)
    action = torch.tanh(force @ mixing)[:, None].expand(-1, CHUNK, -1)
    return {
        "observation.images.front": torch.rand(batch_size, 3, IMAGE, IMAGE, generator=generator),
        "observation.state": torch.randn(batch_size, STATE_DIM, generator=generator),
        "observation.force": force,
        "observation.language.tokens": torch.randint(0, 1024, (batch_size, PROMPT_LEN), generator=generator),
        "observation.language.attention_mask": torch.ones(batch_size, PROMPT_LEN, dtype=torch.bool),
        "action": action.contiguous(),
    }


def train(policy: SizedPI0Policy, steps: int, batch_size: int = 16, seed: int = 0) -> float:
    """Adam for ``steps`` steps on fresh batches; returns the mean loss of the last 20% of steps."""
    generator = torch.Generator().manual_seed(seed)
    optimizer = torch.optim.Adam([p for p in policy.parameters() if p.requires_grad], lr=1e-3)
    policy.train()
    losses = []
    for _ in range(steps):
        loss, _ = policy.forward(force_task_batch(batch_size, generator))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    tail = losses[-max(1, steps // 5) :]
    return sum(tail) / len(tail)


def action_change_with_force(policy: SizedPI0Policy, seed: int = 1) -> float:
    """Mean |a(force) - a(-force)| of predicted chunks, same observation and noise."""
    generator = torch.Generator().manual_seed(seed)
    batch = force_task_batch(8, generator)
    flipped = dict(batch, **{"observation.force": -batch["observation.force"]})
    actions = []
    for b in (batch, flipped):
        torch.manual_seed(seed)
        actions.append(policy.predict_action_chunk(b))
    return (actions[0] - actions[1]).abs().mean().item()


def main(steps: int = 300) -> dict:
    torch.set_num_threads(1)
    base = small_pi0()
    wrapped = wrap_policy(small_pi0(), ForceAdapterConfig())
    result = {
        "steps": steps,
        "final_loss_pi0": train(base, steps),
        "final_loss_pi0_with_force_adapter": train(wrapped, steps),
        "action_change_when_force_flips_pi0": action_change_with_force(base),
        "action_change_when_force_flips_pi0_with_force_adapter": action_change_with_force(wrapped),
    }
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    print(json.dumps(main(parser.parse_args().steps), indent=2))
