"""The condition kinds: names that print and parse themselves, the options each adds to lerobot-eval, and a
kind added as one row of the table (``control_rate``, evaluated at another control rate)."""

import pytest
from bench_argv import option
from bench_cells import cell
from force_adapter_bench import commands
from force_adapter_bench.conditions import CONDITION_KINDS, Condition
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.report import render_markdown

BASE = 'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n'
LAYOUT = Layout(commands.Path("/o"), commands.Path("/r"))


@pytest.mark.parametrize(
    ("name", "kind", "arg"),
    [("nominal", "nominal", ""), ("force_zero", "force_zero", ""), ("step_2000", "step", "2000"),
     ("fault_drift_2", "fault", "drift_2"), ("variant_occluded", "variant", "occluded"), ("actions_5", "actions", "5"),
     ("control_rate_25", "control_rate", "25")],
)  # fmt: skip
def test_a_condition_is_its_name_parsed_into_kind_and_argument(name, kind, arg):
    condition = Condition(name)
    assert (condition.kind, condition.arg) == (kind, arg) and condition == name
    assert Condition.of(kind, arg) == name and {name: 1}[condition] == 1  # it keys what its name keys


@pytest.mark.parametrize("name", ["nominal_2", "step_", "force", "replay", ""])
def test_a_name_of_no_kind_is_refused_naming_the_kinds(name):
    with pytest.raises(ValueError, match=r"is no evaluation condition; conditions are nominal, force_zero"):
        Condition(name)


def test_each_kind_adds_its_own_options_to_lerobot_eval():
    plan = parse_plan(BASE + "[eval]\naction_steps = [5]\ncurve = [500]\ncontrol_rates = [25]\n[train]\nsteps = 1000\n")
    argv = lambda condition: commands.eval_argv(plan, LAYOUT, "press_pump", "fvlmoe", condition, "cpu")
    assert option(argv("force_zero"), "env.force_override") == "zero"
    assert option(argv("force_replay"), "env.force_override") == str(LAYOUT.force_traces("press_pump"))
    assert option(argv("actions_5"), "policy.n_action_steps") == "5"
    assert option(argv("step_500"), "policy.path").endswith("checkpoints/000500/pretrained_model")
    assert option(argv("control_rate_25"), "env.fps") == "25"
    assert not any(arg.startswith("--env.fps") for arg in argv("nominal"))
    assert next(iter(CONDITION_KINDS)) == "nominal"


def test_control_rates_are_evaluated_for_every_policy_and_shown_with_the_generalization_cells():
    plan = parse_plan(BASE + "[eval]\ncontrol_rates = [10, 25]\nsensitivity = false\n")
    assert plan.conditions("press_pump", "none") == ["nominal", "control_rate_10", "control_rate_25"]
    cells = {("press_pump", f, c): cell("press_pump", f, c, k) for f in plan.fusions
             for c, k in (("nominal", 3), ("control_rate_10", 1), ("control_rate_25", 2))}  # fmt: skip
    text = render_markdown(plan, cells, {}, {"cpu": "x", "cores": 2, "python": "3.12"})
    assert "| policy | `press_pump` 10 Hz | `press_pump` 25 Hz |" in text


@pytest.mark.parametrize(
    ("rates", "error"),
    [("[20]", "other than the recordings' 20, got 20"), ("[30]", "dividing the simulator's 500 Hz physics"),
     ("[0]", "got 0"), ("[25, 25]", r"must not repeat a rate, got \[25, 25\]")],
)  # fmt: skip
def test_a_control_rate_the_simulator_cannot_run_or_that_is_the_recordings_is_refused(rates, error):
    with pytest.raises(ValueError, match=rf"plan: eval.control_rates .*{error}"):
        parse_plan(BASE + f"[eval]\ncontrol_rates = {rates}\n")
