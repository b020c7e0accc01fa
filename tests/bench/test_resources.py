"""What a plan's stages ask a cluster for (``[resources.<kind>]``), and a training on several GPUs."""

import pytest
from force_adapter_bench import commands
from force_adapter_bench.cli import main
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan import Resources
from force_adapter_bench.plan_file import parse_plan

BASE = 'name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n'
LAYOUT = Layout(commands.Path("/o"), commands.Path("/r"))


def test_stages_ask_for_one_cpu_and_on_cuda_one_gpu_where_they_run_a_policy_unless_the_plan_says_otherwise():
    plan = parse_plan(BASE)
    assert plan.resources_of("record", "cuda") == Resources(cpus=1.0, gpus=0.0)
    assert plan.resources_of("train", "cuda").gpus == plan.resources_of("eval", "cuda").gpus == 1.0
    assert plan.resources_of("train", "cpu").gpus == 0.0
    sized = parse_plan(BASE + "[resources.train]\ncpus = 4\ngpus = 1\nmemory_gb = 16\n")
    assert sized.resources_of("train", "cpu") == Resources(cpus=4, gpus=1, memory_gb=16)
    assert sized.resources_of("train", "cpu").memory_bytes == 16 * 2**30
    assert sized.resources_of("eval", "cpu") == Resources()  # the other kinds keep the defaults
    assert sized == plan  # where a stage runs changes nothing it computes


@pytest.mark.parametrize(
    ("table", "error"),
    [("[resources.training]\ncpus = 1\n", r"plan \[resources\]: unknown keys \['training'\]"),
     ("[resources.train]\ncpu = 1\n", r"plan \[resources.train\]: unknown keys \['cpu'\]"),
     ("[resources.train]\ncpus = -1\n", "plan: resources.train.cpus must be a finite number >= 0, got -1"),
     ("[resources.eval]\ncpus = 0\n", "resources.eval.cpus and gpus are both 0: a stage needs a CPU or a GPU"),
     ("[resources.train]\ngpus = 2.5\n", "resources.train.gpus must be a whole number above 1 .one process a GPU., got 2.5"),
     ("[resources.train]\nmemory_gb = inf\n", "resources.train.memory_gb must be a finite number >= 0, got inf")],
)  # fmt: skip
def test_a_resource_table_that_no_cluster_could_honour_is_refused_naming_its_key(table, error):
    with pytest.raises(ValueError, match=error):
        parse_plan(BASE + table)


def test_a_training_on_several_gpus_is_launched_by_accelerate_and_resumed_the_same_way(tmp_path):
    plan = parse_plan(BASE + "[resources.train]\ngpus = 4\n")
    argv = commands.train_argv(plan, LAYOUT, "press_pump", "none", "cuda")
    assert argv[1:6] == ["launch", "--multi_gpu", "--num_processes=4", "-m", "lerobot.scripts.lerobot_train"]
    assert argv[0].endswith("/accelerate") and "--policy.device=cuda" in argv
    checkpoint = tmp_path / "pretrained_model"
    checkpoint.mkdir()
    (checkpoint / "train_config.json").write_text('{"policy": {}}')
    assert commands.resume_argv(plan, LAYOUT, "press_pump", "none", checkpoint)[1:6] == argv[1:6]
    single = commands.train_argv(parse_plan(BASE), LAYOUT, "press_pump", "none", "cuda")
    assert single[0].endswith("/lerobot-train") and single[1:] == argv[6:]


def test_several_gpus_a_training_without_cuda_is_refused_before_anything_runs(tmp_path, capsys):
    (tmp_path / "p.toml").write_text(BASE + "[resources.train]\ngpus = 2\n")
    assert main(["run", str(tmp_path / "p.toml"), "--output", str(tmp_path / "out")]) == 2
    assert "[resources.train] gpus = 2 trains on several GPUs: run with --device cuda" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
