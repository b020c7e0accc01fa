"""A wrapped pi0 trained on a task that only force can solve uses the force (runs the README example)."""

from pathlib import Path

from script_loader import load_script

EXAMPLE = Path(__file__).parents[3] / "examples" / "train_force_synthetic.py"


def test_wrapped_policy_learns_to_use_force():
    example = load_script(EXAMPLE)
    result = example.main(steps=200)
    assert result["final_loss_pi0_with_force_adapter"] < 0.7 * result["final_loss_pi0"]
    assert result["action_change_when_force_flips_pi0"] == 0.0
    assert result["action_change_when_force_flips_pi0_with_force_adapter"] > 0.2
