"""The demo_policies plan trains the claims plan's seed-1001 runs of pi0 and pi0 + FVLMoE on press_pump again:
the same recording, tokenizer, training (but for its folder) and evaluation seeds as those claims runs."""

import hashlib
import json
from pathlib import Path

from bench_argv import option
from force_adapter_bench import commands
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan
from plan_tokenizer import plan_tokenizer_bytes

DEMO, CLAIMS = load_plan("demo_policies"), load_plan("claims")
LAYOUT = Layout(commands.Path("/o"), commands.Path("/r"))
RUNS = {"none_flow4": "none_flow4_seed1001", "fvlmoe_flow4_augmented": "fvlmoe_flow4_augmented_seed1001"}


def test_its_runs_are_the_claims_runs_of_training_seed_1001(tmp_path):
    assert DEMO.runs == tuple(RUNS)
    for run, claimed in RUNS.items():
        assert DEMO.train_seed_of(run) == CLAIMS.train_seed_of(claimed) == 1001
        ours, theirs = (commands.train_argv(plan, LAYOUT, "press_pump", r, "cpu") for plan, r in
                        ((DEMO, run), (CLAIMS, claimed)))  # fmt: skip
        assert option(ours, "output_dir") == str(LAYOUT.train_dir("press_pump", run))
        folder = {f"--output_dir={LAYOUT.train_dir('press_pump', r)}" for r in (run, claimed)}
        assert [a for a in ours if a not in folder] == [a for a in theirs if a not in folder]
        evaluation = [commands.eval_argv(plan, LAYOUT, "press_pump", r, "nominal", "cpu") for plan, r in
                      ((DEMO, run), (CLAIMS, claimed))]  # fmt: skip
        assert option(evaluation[0], "seed") == option(evaluation[1], "seed") == "100000"
    assert commands.record_argv(DEMO, LAYOUT, "press_pump") == commands.record_argv(CLAIMS, LAYOUT, "press_pump")
    assert plan_tokenizer_bytes(DEMO, tmp_path) == plan_tokenizer_bytes(CLAIMS, tmp_path)


def test_the_committed_policies_are_its_trainings_checkpoints():
    """``policies/press_pump/<run>`` is what the plan's training of <run> left: its weights' digest is the one
    every cell of the run in the committed results names."""
    root = Path(__file__).parents[2]
    for run in RUNS:
        weights = root / "policies" / "press_pump" / run / "model.safetensors"
        digest = hashlib.sha256(weights.read_bytes()).hexdigest()
        cells = (root / "benchmarks/results/closed_loop/demo_policies/cells").glob(f"press_pump__{run}__*.json")
        named = {json.loads(cell.read_text())["checkpoint_sha256"] for cell in cells}
        assert named == {digest}, run
