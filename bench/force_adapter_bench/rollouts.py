"""Rollouts of one checkpoint in this process, through LeRobot's own evaluation loop
(`lerobot.scripts.lerobot_eval.rollout`), for the tools that need more of an episode than
``lerobot-eval`` keeps: the router's routings, a video's frames and force readings.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Rollout:
    """One episode: its seed, its length in control steps, whether it succeeded, and what was kept of it."""

    seed: int
    length: int
    success: bool
    frames: np.ndarray | None = None  # [length + 1, h, w, 3] uint8: the front camera after reset and each step
    force: np.ndarray | None = None  # [length + 1, 6]: the force reading the policy observed, N and N m


@dataclass
class Roller:
    """A loaded policy with its processors and one simulator env: ``run(seed)`` rolls out one episode."""

    policy: Any
    env: Any
    processors: tuple[Any, Any, Any, Any]  # env pre, env post, policy pre, policy post

    def run(self, seed: int, on_action: Callable[[Any], None] | None = None, keep: bool = False) -> Rollout:
        """Roll out the episode of ``seed``; ``on_action(policy)`` after every action; ``keep``: its frames and force.

        The random generators are seeded with ``seed`` first, so that an episode's flow-matching noise, and
        with it its outcome, is the same at every call (it is not the noise ``lerobot-eval`` drew for that
        scene in its batch: a cell's episode of the same scene may end otherwise)."""
        import torch
        from lerobot.scripts.lerobot_eval import rollout
        from lerobot.utils.random_utils import set_seed

        set_seed(seed)
        frames: list[np.ndarray] = []
        render = (lambda env: frames.append(np.asarray(env.call("render"))[0])) if keep else None
        with torch.no_grad(), contextlib.redirect_stderr(io.StringIO()):  # its progress bar, a line a step
            data = rollout(self.env, self.policy, *self.processors, seeds=[seed], return_observations=keep,
                           render_callback=render, predicted_latents_callback=on_action)  # fmt: skip
        done = data["done"][0]
        length = int(done.int().argmax()) + 1 if bool(done.any()) else len(done)
        success = bool(data["success"][0][:length].any())
        if not keep:
            return Rollout(seed, length, success)
        force = data["observation"]["observation.force"][0, : length + 1].cpu().numpy()
        return Rollout(seed, length, success, np.stack(frames[: length + 1]), force)


@contextmanager
def loaded(checkpoint: Path, task: str, device: str = "cpu", wrist_camera: str = "legacy") -> Iterator[Roller]:
    """``checkpoint`` (a ``pretrained_model`` folder) loaded as ``lerobot-eval`` loads it, on one env of ``task``
    with the wrist camera it was trained with (``wrist_camera``, its plan's); the env closes on exit."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.envs.factory import make_env, make_env_pre_post_processors
    from lerobot.policies.factory import make_policy, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins
    from lerobot_env_forcesim.lerobot_config import ForceSimEnvConfig

    register_third_party_plugins()  # the policy types of plugins (pi0_force), as LeRobot's own commands do
    policy_cfg = PreTrainedConfig.from_pretrained(checkpoint)
    policy_cfg.pretrained_path, policy_cfg.device = str(checkpoint), device
    image_size = next(f.shape[-1] for f in policy_cfg.input_features.values() if len(f.shape) == 3)
    env_cfg = ForceSimEnvConfig(task=task, image_size=image_size, wrist_camera=wrist_camera)
    env = make_env(env_cfg, n_envs=1)[task][0]  # keyed by task
    try:
        policy = make_policy(cfg=policy_cfg, env_cfg=env_cfg).eval()
        pre, post = make_pre_post_processors(policy_cfg=policy_cfg, pretrained_path=str(checkpoint),
                                             preprocessor_overrides={"device_processor": {"device": device}})  # fmt: skip
        yield Roller(policy, env, (*make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg), pre, post))
    finally:
        env.close()
