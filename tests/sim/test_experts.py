"""The scripted experts succeed on seeded episodes; the variants that ignore the F/T sensor do not."""

import pytest
from lerobot_env_forcesim.experts import make_expert, run_episode

SEEDS = range(3)


@pytest.mark.parametrize("task", ["insert_plug", "press_pump", "wipe_board"])
def test_the_force_guided_expert_succeeds_and_the_blind_one_mostly_fails(make_env, task):
    env = make_env(task)
    guided = [run_episode(env, make_expert(task), seed) for seed in SEEDS]
    assert all(info["is_success"] for info in guided), [round(i["peak_force"], 1) for i in guided]
    assert all(info["peak_force"] <= env.task.force_limit for info in guided)
    blind = [run_episode(env, make_expert(task, use_force=False), seed) for seed in SEEDS]
    assert sum(info["is_success"] for info in blind) <= 1


def test_unknown_tasks_have_no_expert():
    with pytest.raises(ValueError, match="no expert for task 'stack_cups'"):
        make_expert("stack_cups")
