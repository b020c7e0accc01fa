"""A plan's checkpoint variants: policies trained already, evaluated (never trained) once their digest,
type and fusion are the plan's."""

import hashlib
import json
from pathlib import Path

import pytest
import torch
from bench_stages import graph, needs, to_run
from force_adapter_bench.checkpoints import pretrained_record
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan, parse_plan
from force_adapter_bench.processes import StageFailed
from force_adapter_bench.work import check_pretrained, training_record
from safetensors.torch import save_file

REPOSITORY = Path(__file__).parents[2]


def checkpoint(folder: Path, fusion: str = "fvlmoe", policy_type: str = "pi0_force") -> str:
    """A small stand-in of a ``pretrained_model`` folder; its weights' SHA-256."""
    folder.mkdir(parents=True)
    save_file({"weight": torch.ones(3, 4), "training_rng.state": torch.zeros(2)}, str(folder / "model.safetensors"))
    (folder / "config.json").write_text(json.dumps({"type": policy_type, "force_adapter": {"fusion": fusion}}))
    (folder / "train_config.json").write_text(json.dumps({"steps": 6000, "seed": 1001}))
    return hashlib.sha256((folder / "model.safetensors").read_bytes()).hexdigest()


def plan_of(folder: Path, digest: str, extra: str = "", fusions: str = '["shipped", "none"]'):
    return parse_plan(
        f'name = "t"\ntasks = ["press_pump"]\nfusions = {fusions}\n[variants.shipped]\nfusion = "fvlmoe"\n'
        f'checkpoint = "{folder}"\nsha256 = "{digest}"\n{extra}[train]\nseeds = 2\n[eval]\ncurve = [500]\n'
    )


def test_a_checkpoint_variant_is_one_run_evaluated_without_training_or_curve(tmp_path):
    digest = checkpoint(tmp_path / "policy")
    plan = plan_of(tmp_path / "policy", digest)
    assert plan.runs == ("shipped", "none", "none_seed1001")  # one run, whatever train.seeds says
    assert plan.pretrained("shipped") == tmp_path / "policy" and plan.pretrained("none") is None
    assert [str(c) for c in plan.conditions("press_pump", "shipped")] == ["nominal", "force_zero", "force_replay"]
    stages = graph(plan, Layout(tmp_path / "o", tmp_path / "r"))
    assert "train/press_pump/shipped" not in stages
    assert needs(stages["eval/press_pump/shipped/nominal"]) == ()
    assert needs(stages["eval/press_pump/shipped/force_replay"]) == ("record/press_pump",)
    assert f"--policy.path={tmp_path / 'policy'}" in stages["eval/press_pump/shipped/nominal"].commands[0]
    # its cells need nothing, so they come first among the task's stages
    task_stages = [name for name in to_run(stages.values()) if name.startswith(("train/", "eval/"))]
    assert task_stages[:3] == [f"eval/press_pump/shipped/{c}" for c in ("nominal", "force_zero", "force_replay")]


def test_replayed_force_false_keeps_the_zeroed_cells_only(tmp_path):
    plan = plan_of(tmp_path / "policy", "0" * 64, extra="")
    zeroed = parse_plan(plan.source.replace("[eval]\n", "[eval]\nreplayed_force = false\n"))
    assert [str(c) for c in zeroed.conditions("press_pump", "shipped")] == ["nominal", "force_zero"]


@pytest.mark.parametrize(
    ("variant", "message"),
    [
        ('fusion = "fvlmoe"\ncheckpoint = "p"\n', r"must give both checkpoint .* and sha256 .*got 'p' and ''"),
        ('fusion = "fvlmoe"\ncheckpoint = "p"\nsha256 = "abc"\n', r"64 hex digits\), got 'p' and 'abc'"),
        ('fusion = "fvlmoe"\nsha256 = "' + "a" * 64 + '"\n', r"must give both checkpoint"),
        ('fusion = "fvlmoe"\ncheckpoint = "p"\nsha256 = "' + "a" * 64 + '"\nforce_adapter = { flow_samples = 4 }\n',
         r"\[variants.shipped\] is a trained checkpoint, which holds its settings; it must not set force_adapter"),
    ],
)  # fmt: skip
def test_a_checkpoint_variant_without_its_digest_or_with_training_settings_is_refused(variant, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(f'name = "t"\ntasks = ["press_pump"]\nfusions = ["shipped"]\n[variants.shipped]\n{variant}')


def test_a_dagger_round_of_a_checkpoint_is_refused():
    text = (
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["shipped", "again"]\n[variants.shipped]\nfusion = "none"\n'
        f'checkpoint = "p"\nsha256 = "{"a" * 64}"\n[variants.again]\ndagger_of = "shipped"\n'
    )
    with pytest.raises(ValueError, match=r"\[variants.again\] is a DAgger round of 'shipped', a trained checkpoint"):
        parse_plan(text)


def test_the_record_of_a_checkpoint_comes_from_its_files_once_its_digest_is_the_plans(tmp_path):
    digest = checkpoint(tmp_path / "policy")
    plan, layout = plan_of(tmp_path / "policy", digest), Layout(tmp_path / "o", tmp_path / "r")
    record = training_record(plan, layout, "press_pump", "shipped")
    assert record == {"parameters": 12, "checkpoint_sha256": digest, "steps": 6000, "seed": 1001, "type": "pi0_force",
                      "fusion": "fvlmoe", "pretrained": str(tmp_path / "policy")}  # fmt: skip
    check_pretrained(plan, layout)  # no error


def test_a_damaged_missing_or_mismatched_checkpoint_is_refused_naming_what_differs(tmp_path):
    digest = checkpoint(tmp_path / "policy")
    layout = Layout(tmp_path / "o", tmp_path / "r")
    weights = tmp_path / "policy" / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[-1] ^= 1
    weights.write_bytes(bytes(data))
    found = hashlib.sha256(bytes(data)).hexdigest()
    with pytest.raises(StageFailed, match=rf"shipped: {weights} has SHA-256 {found}, not the {digest} the plan names"):
        check_pretrained(plan_of(tmp_path / "policy", digest), layout)
    with pytest.raises(StageFailed, match=r"checkpoint .*elsewhere has no model.safetensors: is it a LeRobot"):
        check_pretrained(plan_of(tmp_path / "elsewhere", digest), layout)
    other = checkpoint(tmp_path / "other", fusion="state_concat")
    with pytest.raises(StageFailed, match=r"is a fusion 'state_concat' policy, the plan says 'fvlmoe'"):
        check_pretrained(plan_of(tmp_path / "other", other), layout)
    pi05 = checkpoint(tmp_path / "pi05", policy_type="pi05_force")
    with pytest.raises(StageFailed, match=r"is a type 'pi05_force' policy, the plan says 'pi0_force'"):
        check_pretrained(plan_of(tmp_path / "pi05", pi05), layout)


def test_a_relative_checkpoint_folder_is_the_working_directorys_and_missing_it_says_so(tmp_path, monkeypatch):
    digest = checkpoint(tmp_path / "policies" / "p")
    monkeypatch.chdir(tmp_path)
    plan = plan_of(Path("policies/p"), digest)
    assert training_record(plan, Layout(tmp_path / "o", tmp_path / "r"), "press_pump", "shipped")["steps"] == 6000
    monkeypatch.chdir(tmp_path / "policies")
    with pytest.raises(ValueError, match=rf"checkpoint policies/p \(relative to {tmp_path / 'policies'}\) has no"):
        pretrained_record(Path("policies/p"), digest)


def test_the_demo_plan_names_the_shipped_policies_by_their_committed_digests():
    demo = load_plan("demo")
    for run in ("shipped_none", "shipped_fvlmoe"):
        folder = REPOSITORY / demo.pretrained(run)
        weights = hashlib.sha256((folder / "model.safetensors").read_bytes()).hexdigest()
        assert weights == demo.variants[run].sha256
        assert json.loads((folder / "config.json").read_text())["force_adapter"]["fusion"] == demo.fusion_of(run)
    assert demo.primary == (("shipped_fvlmoe", "shipped_none"),) and demo.eval.seeds == list(range(400_000, 400_050))
