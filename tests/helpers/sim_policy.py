"""A random tiny ``pi0_force`` checkpoint for the simulated robot's features, for deployment tests."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot_policy_pi0_force import PI0ForceConfig
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy
from lerobot_policy_pi0_force.processor_pi0_force import make_pi0_force_pre_post_processors
from offline_assets import install_tokenizer, tiny_settings

CAMERAS = ("front", "wrist")
DIMS = {"observation.state": 7, "observation.force": 6, "action": 6}  # the tool pose, the wrench, a delta pose


def identity_stats(dim: int) -> dict:
    return {"mean": torch.zeros(dim), "std": torch.ones(dim), "min": -torch.ones(dim), "max": torch.ones(dim),
            "q01": -torch.ones(dim), "q99": torch.ones(dim)}  # fmt: skip


def save_sim_policy(folder: Path) -> Path:
    """Saves the policy and its processors with identity statistics (normalized = raw) in ``folder``."""
    install_tokenizer()
    size = tiny_settings("pi0")["image_resolution"]
    inputs = {f"observation.images.{c}": PolicyFeature(FeatureType.VISUAL, (3, *size)) for c in CAMERAS}
    inputs |= {"observation.state": PolicyFeature(FeatureType.STATE, (DIMS["observation.state"],)),
               "observation.force": PolicyFeature(FeatureType.ENV, (DIMS["observation.force"],))}  # fmt: skip
    output = {"action": PolicyFeature(FeatureType.ACTION, (DIMS["action"],))}
    config = PI0ForceConfig(**tiny_settings("pi0"), input_features=inputs, output_features=output)
    torch.manual_seed(0)
    PI0ForcePolicy(config).save_pretrained(folder)
    stats = {key: identity_stats(dim) for key, dim in DIMS.items()}
    for pipeline in make_pi0_force_pre_post_processors(config, stats):
        pipeline.save_pretrained(folder)
    return folder


def record_forces(monkeypatch) -> tuple[list, list]:
    """The forces ``PI0ForcePolicy.predict_action_chunk`` is given (after its processors) and the wrenches a
    `WithFTSensor` robot's sensor read, appended as a rollout runs."""
    from lerobot_robot_ft import AXES, WithFTSensor

    given, observed = [], []
    predict, observe = PI0ForcePolicy.predict_action_chunk, WithFTSensor.get_observation

    def recording_predict(self, batch, **kwargs):
        given.append(batch["observation.force"].clone())
        return predict(self, batch, **kwargs)

    def recording_observe(self):
        observation = observe(self)
        observed.append(np.array([observation[f"force.{axis}.pos"] for axis in AXES]))
        return observation

    monkeypatch.setattr(PI0ForcePolicy, "predict_action_chunk", recording_predict)
    monkeypatch.setattr(WithFTSensor, "get_observation", recording_observe)
    return given, observed


def assert_each_force_given_was_sensed(given: list, observed: list) -> None:
    """Every force the policy got is one the sensor read: through the state (and the wire) and back."""
    assert given and observed
    sensed = np.stack(observed)
    for force in given:
        assert force.shape == (1, 6)
        assert np.abs(sensed - force.numpy()).max(axis=1).min() < 1e-5


def run_lerobot_rollout(monkeypatch, argv: list[str]) -> None:
    """``lerobot-rollout`` with ``argv`` in this process, leaving the signal handlers as it found them
    (LeRobot installs its own for SIGINT and SIGTERM)."""
    from lerobot.scripts import lerobot_rollout

    monkeypatch.setattr(sys, "argv", argv)
    handlers = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        lerobot_rollout.main()
    finally:
        for signum, handler in handlers.items():
            signal.signal(signum, handler)
