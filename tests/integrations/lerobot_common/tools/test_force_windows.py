"""``force-adapter-force-windows``: each frame gets its last K and next H readings, clamped to its episode."""

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from offline_assets import FRAMES, folder_digest, make_force_dataset

from force_adapter_lerobot.tools.force_windows import main


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    root = tmp_path_factory.mktemp("windows") / "force"
    make_force_dataset(root, episodes=2)
    return root


def test_the_windows_hold_the_neighbouring_readings_of_the_same_episode(source, tmp_path, capsys):
    before = folder_digest(source)
    assert (
        main(["--input-root", str(source), "--output-root", str(tmp_path / "out"), "--history", "3", "--future", "4"])
        == 0
    )
    assert folder_digest(source) == before
    assert "observation.force_history (3, 6), observation.force_future (4, 6)" in capsys.readouterr().out
    result = LeRobotDataset("local/out", root=tmp_path / "out")
    table = result.hf_dataset.with_format("numpy")
    force = np.stack(table["observation.force"])
    history, future = np.stack(table["observation.force_history"]), np.stack(table["observation.force_future"])
    for row in range(len(force)):
        start = (row // FRAMES) * FRAMES  # the episode's first frame
        end = start + FRAMES - 1
        past = [max(start, row - k) for k in (2, 1, 0)]
        ahead = [min(end, row + k) for k in (1, 2, 3, 4)]
        np.testing.assert_array_equal(history[row], force[past])
        np.testing.assert_array_equal(future[row], force[ahead])
    stats, own = result.meta.stats["observation.force_history"], result.meta.stats["observation.force"]
    np.testing.assert_allclose(stats["mean"], np.broadcast_to(own["mean"], (3, 6)))  # each reading as the force
    np.testing.assert_allclose(
        result.meta.stats["observation.force_future"]["std"], np.broadcast_to(own["std"], (4, 6))
    )
    assert result.meta.total_episodes == 2 and len(result) == 2 * FRAMES


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--history", "1"], "ask for a window: --history K > 1 and/or --future H > 0, got 1 and 0"),
        (["--history", "2", "--input-root", "{tmp}/none"], "does not exist"),
        (["--future", "2", "--output-root", "{source}/sub"], "is inside --input-root"),
    ],
)
def test_bad_requests_write_nothing_and_say_why(source, tmp_path, capsys, args, message):
    given = {"--input-root": str(source), "--output-root": str(tmp_path / "out")}
    args = [a.replace("{tmp}", str(tmp_path)).replace("{source}", str(source)) for a in args]
    for flag, value in given.items():
        if flag not in args:
            args += [flag, value]
    assert main(args) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("flag", ["--history", "--future"])
def test_a_window_longer_than_every_episode_is_refused(source, tmp_path, capsys, flag):
    args = ["--input-root", str(source), "--output-root", str(tmp_path / "out"), flag, str(FRAMES + 1)]
    assert main(args) == 2
    assert (
        f"{flag} {FRAMES + 1} is longer than every episode (the longest has {FRAMES} frames)" in capsys.readouterr().err
    )
    assert not (tmp_path / "out").exists()


def test_a_reading_that_is_not_finite_is_refused_naming_its_episode_and_frame(tmp_path, capsys):
    """It would be copied into the next frames' windows, and training would fail naming batch indices."""
    make_force_dataset(tmp_path / "nan", episodes=2, nan_at=(1, 2))
    assert main(["--input-root", str(tmp_path / "nan"), "--output-root", str(tmp_path / "out"), "--history", "3"]) == 2
    assert "observation.force is not finite in 1 frames (episode 1 frame 2)" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
