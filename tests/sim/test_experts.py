"""The scripted experts succeed on seeded episodes; the variants that ignore the F/T sensor do not."""

import json
from pathlib import Path

import numpy as np
import pytest
from lerobot_env_forcesim.experts import make_expert, run_episode
from lerobot_env_forcesim.tasks.press_pump_v1 import STROKES

SEEDS = range(3)
REFERENCES = Path(__file__).parents[2] / "benchmarks/results/closed_loop/recipe_combined/references"


@pytest.mark.parametrize("task", ["insert_plug", "press_pump", "press_pump_v1", "wipe_board"])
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


def test_press_pump_v1_hides_a_stroke_of_random_length_that_only_the_force_finds(make_env):
    """The stroke differs by seed within its range and the joint's stop sits at its end; pressing to one
    depth, as the blind expert does, overloads a short stroke and leaves a long one unfinished."""
    env = make_env("press_pump_v1", cameras=())
    strokes, blind = {}, {}
    for seed in range(12):
        blind[seed] = run_episode(env, make_expert("press_pump_v1", use_force=False), seed)
        strokes[seed] = env.task.stroke
        assert env.model.jnt_range[env.task.joint.id].tolist() == pytest.approx([-strokes[seed], 0.0])
    assert all(STROKES[0] <= s <= STROKES[1] for s in strokes.values()) and np.ptp(list(strokes.values())) > 0.02
    short, long_ = min(strokes, key=strokes.get), max(strokes, key=strokes.get)
    assert blind[short]["peak_force"] > env.task.force_limit and not blind[short]["is_success"]
    assert blind[long_]["max_stroke_fraction"] < 0.95 and not blind[long_]["is_success"]
    for seed in (short, long_):
        guided = run_episode(env, make_expert("press_pump_v1"), seed)
        assert guided["is_success"] and 0.95 <= guided["max_stroke_fraction"] < 1.2, (seed, guided)


@pytest.mark.parametrize("expert", ["expert", "blind_expert"])
def test_press_pump_replays_its_committed_references_episode_for_episode(make_env, expert):
    """press_pump_v1 shares press_pump's code: v0's episodes must stay what its results were measured on."""
    env = make_env("press_pump", cameras=())
    committed = json.loads((REFERENCES / f"press_pump__{expert}.json").read_text())["per_episode"][:4]
    for episode in committed:
        info = run_episode(env, make_expert("press_pump", use_force=expert == "expert"), episode["seed"])
        assert info["is_success"] == episode["success"]
        assert info["peak_force"] == pytest.approx(episode["peak_force"], rel=1e-9)
        assert info["max_stroke_fraction"] == pytest.approx(episode["max_stroke_fraction"], rel=1e-9)
