"""`make_pi0_force_pre_post_processors`: the force is normalized with the dataset's statistics."""

import pytest
import torch
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot_policy_pi0_force.processor_pi0_force import make_pi0_force_pre_post_processors
from lerobot_policy_pi0_force.testing import tiny_force_config as force_config
from offline_assets import install_tokenizer

from force_adapter import ForceAdapterConfig
from force_adapter_lerobot.processor import ForceShapeProcessorStep
from force_adapter_lerobot.testing import tiny_stats

FORCE = torch.tensor([[1.0, -2.0, 3.0, 0.5, 0.0, -1.0]])
STATS = tiny_stats()


def preprocess(config, stats=STATS) -> dict:
    install_tokenizer()
    pre, _ = make_pi0_force_pre_post_processors(config, stats)
    batch = {"observation.force": FORCE.clone(), "observation.state": torch.zeros(1, 5), "task": ["press the button"]}
    return pre(batch)


@pytest.mark.parametrize(
    ("mode", "expected"),
    [
        (NormalizationMode.MEAN_STD, (FORCE - STATS["observation.force"]["mean"]) / 2.0),
        (NormalizationMode.MIN_MAX, FORCE / 4.0),
        (NormalizationMode.IDENTITY, FORCE),
    ],
)
def test_the_force_is_normalized_in_the_configured_mode(mode, expected):
    batch = preprocess(force_config(force_normalization=mode))
    torch.testing.assert_close(batch["observation.force"], expected, rtol=1e-5, atol=1e-6)
    assert batch["observation.language.tokens"].shape == (1, force_config().tokenizer_max_length)


def test_statistics_without_the_force_are_refused():
    stats = {k: v for k, v in STATS.items() if k != "observation.force"}
    with pytest.raises(KeyError, match="no entry for the force key 'observation.force'; they cover"):
        preprocess(force_config(), stats)


def test_statistics_missing_what_the_mode_needs_are_refused():
    stats = {**STATS, "observation.force": {"mean": torch.zeros(6), "std": torch.ones(6)}}
    with pytest.raises(KeyError, match=r"needs stats\['observation.force'\]\['q01'\]"):
        preprocess(force_config(force_normalization=NormalizationMode.QUANTILES), stats)
    stats = {**STATS, "observation.force": {"mean": torch.zeros(3), "std": torch.ones(3)}}
    with pytest.raises(ValueError, match=r"must have 6 values, got 3"):
        preprocess(force_config(), stats)


def test_the_pipeline_is_pi0s_with_paligemmas_tokenizer_by_default():
    from lerobot.policies.pi0.processor_pi0 import make_pi0_pre_post_processors

    install_tokenizer()
    config = force_config()
    ours, theirs = make_pi0_force_pre_post_processors(config, STATS), make_pi0_pre_post_processors(config, STATS)
    for mine, reference in zip(ours, theirs, strict=True):
        mine = [s for s in mine.steps if not isinstance(s, ForceShapeProcessorStep)]  # our one addition
        assert [type(s) for s in mine] == [type(s) for s in reference.steps]
        assert [s.get_config() for s in mine] == [s.get_config() for s in reference.steps]


def test_an_unbatched_force_is_batched_and_a_wrong_shape_named():
    install_tokenizer()
    pre, _ = make_pi0_force_pre_post_processors(force_config(), STATS)
    single = {"observation.force": FORCE[0].clone(), "observation.state": torch.zeros(5), "task": "press the button"}
    out = pre(single)["observation.force"]
    assert out.shape == (1, 6) and torch.allclose(out, (FORCE - STATS["observation.force"]["mean"]) / 2.0)
    with pytest.raises(
        ValueError, match=r"observation 'observation.force' must have shape \[6\] or \[B, 6\], got \[1, 3\]"
    ):
        pre({"observation.force": torch.zeros(1, 3), "observation.state": torch.zeros(1, 5), "task": ["press"]})


def test_non_finite_force_statistics_are_refused_naming_the_statistic():
    stats = {**STATS, "observation.force": {**STATS["observation.force"], "std": torch.full((6,), float("nan"))}}
    with pytest.raises(ValueError, match=r"stats\['observation.force'\]\['std'\] is not finite"):
        make_pi0_force_pre_post_processors(force_config(), stats)


@pytest.mark.parametrize(
    ("state_dim", "observation", "expected_state", "expected_force"),
    [
        # LeRobot's robot paths fold WithFTSensor's wrench into the state: its last 6 values become the force.
        (5, {"observation.state": torch.arange(11.0)[None]}, torch.arange(5.0)[None], torch.arange(5.0, 11.0)[None]),
        # Any other width, or a force key present, or no state_dim (older checkpoints): left as it is.
        (5, {"observation.state": torch.arange(9.0)[None]}, torch.arange(9.0)[None], None),
        (5, {"observation.state": torch.arange(11.0)[None], "observation.force": torch.ones(1, 6)},
         torch.arange(11.0)[None], torch.ones(1, 6)),
        (None, {"observation.state": torch.arange(11.0)[None]}, torch.arange(11.0)[None], None),
    ],
)  # fmt: skip
def test_a_state_with_the_wrench_after_it_is_split(state_dim, observation, expected_state, expected_force, caplog):
    step = ForceShapeProcessorStep(key="observation.force", dim=6, state_dim=state_dim)
    out = step.observation(observation)
    split = "taking its last 6 as the force" in caplog.text
    assert split == (expected_force is not None and "observation.force" not in observation)  # said, not silent
    assert torch.equal(out["observation.state"], expected_state)
    if expected_force is None:
        assert "observation.force" not in out
    else:
        assert torch.equal(out["observation.force"], expected_force)


def test_the_pipeline_saves_the_policys_state_size():
    install_tokenizer()
    pre, _ = make_pi0_force_pre_post_processors(force_config(), STATS)
    step = next(s for s in pre.steps if isinstance(s, ForceShapeProcessorStep))
    assert step.get_config() == {"key": "observation.force", "dim": 6, "state_dim": 5, "time_steps": None,
                                 "required": True}  # fmt: skip


def test_a_robot_observation_without_the_force_is_refused_saying_how_to_provide_it():
    step = ForceShapeProcessorStep(key="observation.force", dim=6, state_dim=5, required=True)
    with pytest.raises(KeyError, match=r"has 5 values, not the policy's 5 plus the 6 of a wrench.*rollout_names=true"):
        step.observation({"observation.state": torch.zeros(1, 5)})  # what lerobot-rollout makes of a sensor it drops
    optional = ForceShapeProcessorStep(key="observation.force", dim=6, state_dim=5)  # fusion none
    assert "observation.force" not in optional.observation({"observation.state": torch.zeros(1, 5)})


def window_config(**adapter):
    """A tiny pi0_force with the dataset's force windows among its features (typed as LeRobot types them)."""
    config = force_config(force_adapter=ForceAdapterConfig(**adapter))
    chunk = config.chunk_size
    config.input_features["observation.force_history"] = PolicyFeature(FeatureType.STATE, (3, 6))
    config.input_features["observation.force_future"] = PolicyFeature(FeatureType.STATE, (chunk, 6))
    return config


def test_force_windows_are_normalized_reading_by_reading_with_the_forces_statistics():
    config = window_config(force_history=3, future_force_coef=0.1)
    pre, _ = make_pi0_force_pre_post_processors(config, STATS)  # the dataset has no statistics of its own for them
    history, future = FORCE.repeat(3, 1)[None], FORCE.repeat(config.chunk_size, 1)[None]
    batch = pre({"observation.force": FORCE.clone(), "observation.state": torch.zeros(1, 5), "task": ["press"],
                 "observation.force_history": history, "observation.force_future": future})  # fmt: skip
    expected = (FORCE - STATS["observation.force"]["mean"]) / 2.0
    torch.testing.assert_close(batch["observation.force_history"], expected.expand(1, 3, 6), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(batch["observation.force_future"][0, -1], expected[0], rtol=1e-5, atol=1e-6)
    assert config.force_window_features["observation.force_history"].type is FeatureType.ENV
    assert "observation.force_history" not in config.input_features  # an env never observes it


def test_a_history_without_its_window_feature_is_refused_naming_the_converter():
    config = force_config(force_adapter=ForceAdapterConfig(force_history=3))
    with pytest.raises(ValueError, match="trains on 'observation.force_history' .*force-adapter-force-windows"):
        make_pi0_force_pre_post_processors(config, STATS)
    config = window_config(force_history=4)
    with pytest.raises(ValueError, match=r"'observation.force_history' must have shape \(4, 6\), got \(3, 6\)"):
        make_pi0_force_pre_post_processors(config, STATS)
