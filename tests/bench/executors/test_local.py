"""The local executor: each stage after what it needs, at most ``jobs`` at once, a failure stopping the run."""

import threading
import time

import pytest
from force_adapter_bench.executors import LocalExecutor
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.processes import ProcessRunner, StageFailed
from force_adapter_bench.stages import Stage, StageId

PLAN = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n')


def stage(name, *needs, has_work=True):
    """A stage of the graph named after its letter (a recording of task ``name``)."""
    return Stage(StageId("record", name), tuple(StageId("record", n) for n in needs), (), has_work)


def run(stages, jobs, runner, works, tmp_path):
    executor = LocalExecutor(jobs, runner, work=lambda context, stage: works[stage.id.task]())
    return executor.run(stages, PLAN, Layout(tmp_path / "o", tmp_path / "r"), progress=False)


def test_stages_run_after_what_they_need_and_at_most_jobs_at_once(tmp_path):
    order, active, peak = [], [0], [0]
    lock = threading.Lock()

    def work(name):
        def run():
            with lock:
                active[0] += 1
                peak[0] = max(peak[0], active[0])
            time.sleep(0.05)
            with lock:
                active[0] -= 1
                order.append(name)

        return run

    stages = [stage("a"), stage("b"), stage("c", "a", "b"), stage("d", "a"), stage("x", has_work=False),
              stage("e", "c", "d", "x")]  # fmt: skip
    walls = run(stages, 2, ProcessRunner({}), {name: work(name) for name in "abcdex"}, tmp_path)
    assert peak[0] == 2 and order[-1] == "e" and order.index("c") > max(order.index("a"), order.index("b"))
    assert "x" not in order  # a stage without work is done at once
    assert set(walls) == {f"record/{n}" for n in "abcde"} and all(w >= 0.05 for w in walls.values())


def test_a_failing_stage_stops_the_run_and_names_its_log(tmp_path):
    runner = ProcessRunner({"PATH": "/usr/bin:/bin"})
    ran = []
    works = {"a": lambda: runner.run(["false"], tmp_path / "a.log"), "b": lambda: ran.append(1)}
    with pytest.raises(StageFailed, match=f"false exited with 1; see {tmp_path / 'a.log'}"):
        run([stage("a"), stage("b", "a")], 2, runner, works, tmp_path)
    assert not ran and (tmp_path / "a.log").read_text().startswith("$ false")


def test_a_stage_needing_an_unknown_stage_is_refused_before_anything_runs(tmp_path):
    ran = []
    with pytest.raises(ValueError, match=r"stage record/b needs unknown stages \['record/z'\]"):
        run([stage("a"), stage("b", "z")], 1, ProcessRunner({}), {"a": lambda: ran.append(1)}, tmp_path)
    assert not ran


def test_jobs_below_one_are_refused():
    with pytest.raises(ValueError, match="--jobs must be >= 1, got 0"):
        LocalExecutor(0, ProcessRunner({}))
