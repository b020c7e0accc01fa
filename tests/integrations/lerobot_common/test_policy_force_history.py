"""A force history and the future-force head on every host: the policy's window at inference (one
reading per control step, reset with the policy), a training batch's window, the future-force loss."""

from importlib.metadata import entry_points

import pytest
import torch

from force_adapter import ForceAdapterConfig, FVLMoE, wrap_policy

CASES = {point.name: point.load() for point in entry_points(group="force_adapter.host_cases")}


@pytest.fixture(params=sorted(CASES))
def case(request):
    return CASES[request.param]()


def windows_given(policy) -> list[torch.Tensor]:
    """The force each FVLMoE call gets, recorded."""
    adapter = next(module for module in policy.modules() if isinstance(module, FVLMoE))
    given = []
    adapter.register_forward_pre_hook(lambda module, args: given.append(args[2].clone()))
    return given


def test_select_action_adds_one_reading_per_control_step_and_reset_forgets_them(case):
    policy = wrap_policy(case.make_policy(0), ForceAdapterConfig(force_history=3)).eval()
    policy.config.n_action_steps = 1  # a new chunk at every step: each one shows the window
    batch = case.make_batch()
    readings = [torch.full_like(batch["observation.force"], float(k)) for k in range(5)]
    given = windows_given(policy)
    for reading in readings[:3]:
        policy.select_action({**batch, "observation.force": reading})
    policy.reset()
    policy.select_action({**batch, "observation.force": readings[4]})
    assert [window[0, :, 0].tolist() for window in given] == [[0, 0, 0], [0, 0, 1], [0, 1, 2], [4, 4, 4]]


def test_training_reads_the_batchs_window_and_refuses_a_batch_without_it(case):
    policy = wrap_policy(case.make_policy(0), ForceAdapterConfig(force_history=3)).train()
    batch = case.make_batch()
    window = torch.randn(batch["observation.force"].shape[0], 3, 6)
    given = windows_given(policy)
    policy.forward({**batch, "observation.force_history": window})
    assert torch.equal(given[0], window)
    with pytest.raises(KeyError, match=r"force_history=3 trains on batch\['observation.force_history'\]"):
        policy.forward(batch)


def test_the_future_force_loss_is_weighted_into_the_loss_and_logged(case):
    policy = wrap_policy(case.make_policy(0), ForceAdapterConfig(future_force_coef=0.5)).train()
    batch = case.make_batch()
    horizon = policy.force_adapter_config.horizon
    future = torch.randn(batch["observation.force"].shape[0], horizon, 6)
    torch.manual_seed(1)
    loss, info = policy.forward({**batch, "observation.force_future": future})
    predicted = policy.adapter_output().future_force
    expected = (predicted - future).pow(2).mean()
    assert info["force_adapter/future_force_loss"] == pytest.approx(expected.item(), rel=1e-5)
    assert loss.item() == pytest.approx(info["action_loss"] + 0.5 * expected.item(), rel=1e-5)
    loss.backward()
    assert policy.model.force_adapter.future_force_head.weight.grad.abs().sum() > 0
    with pytest.raises(KeyError, match=r"trains a head against batch\['observation.force_future'\]"):
        policy.forward(batch)


def test_drop_queued_actions_computes_a_new_chunk_at_once_and_keeps_the_force_window(case):
    """LeRobot 0.7's mid-episode drop (a new instruction) is not a new episode: the readings stay."""
    policy = wrap_policy(case.make_policy(0), ForceAdapterConfig(force_history=3)).eval()
    batch = case.make_batch()
    given = windows_given(policy)
    for k in range(2):
        policy.select_action({**batch, "observation.force": torch.full_like(batch["observation.force"], float(k))})
    assert len(given) == 1 and policy.count_queued_actions() > 0  # the second step came from the queue
    policy.drop_queued_actions()
    assert policy.count_queued_actions() == 0
    policy.select_action({**batch, "observation.force": torch.full_like(batch["observation.force"], 2.0)})
    assert [window[0, :, 0].tolist() for window in given] == [[0, 0, 0], [0, 1, 2]]
