"""A training's loss curve read back from its log: steps counted per segment, resumed segments included."""

from force_adapter_bench.training_log import losses

FRESH = "$ /venv/bin/lerobot-train --policy.type=pi0_force --output_dir=/o/train/t/r --steps=2000\n"
RESUMED = "$ /venv/bin/lerobot-train --config_path=/o/train/t/r/checkpoints/001000/pretrained_model/train_config.json --resume=true\n"


def metrics(step: str, loss: float) -> str:
    """A line as LeRobot 0.7.1 prints it, behind tqdm's progress bar (which ends with a carriage return)."""
    return f"Training:  5%| 100/2000 [00:49<48:13,  2.04step/s]\rINFO 2026-12-25 ot_train.py:887 step:{step} smpl:2K loss:{loss} grdn:6.5\n"


def test_the_steps_of_a_fresh_and_a_resumed_segment_are_counted_where_lerobot_rounds_them(tmp_path):
    log = tmp_path / "train.log"
    # a fresh run cut off after step 1,500 (its checkpoint at 1,000), resumed from step 1,000
    first = [metrics("500", 0.9), metrics("1K", 0.5), metrics("1K", 0.45)]
    again = [metrics("1K", 0.44), metrics("2K", 0.3)]
    log.write_text(FRESH + "".join(first) + "some warning\n" + RESUMED + "".join(again))
    assert losses(log, 500) == [(500, 0.9), (1000, 0.5), (1500, 0.44), (2000, 0.3)]


def test_a_log_whose_printed_steps_disagree_or_that_is_gone_gives_no_curve(tmp_path):
    log = tmp_path / "train.log"
    log.write_text(FRESH + metrics("100", 0.9) + metrics("300", 0.5))  # a line lost: not a curve to trust
    assert losses(log, 100) == []
    assert losses(tmp_path / "absent.log", 100) == []
    log.write_text(metrics("100", 0.9))  # metrics before any command line of the bench: no segment
    assert losses(log, 100) == []
