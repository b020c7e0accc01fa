"""`router.profile`: per-step routing placed in task-progress bins, averaged over steps then episodes."""

import csv

import numpy as np
import pytest
from force_adapter_bench.router import Episode, Routing, profile, write_profile


def routing(step: int, experts: list[int], probs: list[float]) -> Routing:
    return Routing(step, np.array(experts), np.array(probs))


def test_each_step_takes_the_routing_of_its_chunk_and_bins_average_steps_then_episodes():
    # 4 steps, chunks at steps 0 and 2 (two guidance tokens each), 2 bins: steps {0, 1} and {2, 3}.
    first = Episode(0, 4, True, [routing(0, [0, 1], [0.8, 0.6]), routing(2, [1, 1], [0.5, 0.7])])
    # 2 steps, one chunk: each bin gets one step.
    second = Episode(1, 2, False, [routing(0, [2, 2], [0.9, 0.9])])
    result = profile([first, second], num_experts=3, bins=2)
    np.testing.assert_allclose(result["top1_share"][0], [(0.5 + 0) / 2, (0.5 + 0) / 2, (0 + 1) / 2])
    np.testing.assert_allclose(result["top1_share"][1], [0, (1 + 0) / 2, (0 + 1) / 2])
    np.testing.assert_allclose(result["top1_prob"][0], [0.4 / 2, 0.3 / 2, 0.9 / 2])
    np.testing.assert_allclose(result["top1_prob"][1], [0, 0.6 / 2, 0.9 / 2])
    assert result["episodes"].tolist() == [2, 2]
    np.testing.assert_allclose(result["top1_share"].sum(1), 1.0)


def test_bins_no_episode_reaches_are_empty_and_a_missing_first_routing_is_refused(tmp_path):
    result = profile([Episode(0, 2, True, [routing(0, [1], [1.0])])], num_experts=2, bins=4)
    assert result["episodes"].tolist() == [1, 0, 1, 0] and np.isnan(result["top1_prob"][1]).all()
    with pytest.raises(ValueError, match="episode of seed 5 has no routing for its first step"):
        profile([Episode(5, 3, True, [routing(1, [0], [1.0])])], num_experts=2)

    paths = write_profile(result, tmp_path, "press_pump", {"episodes": 1})
    assert [p.name for p in paths] == ["router_press_pump.csv", "router_press_pump.png", "router_press_pump.json"]
    rows = list(csv.DictReader(paths[0].open()))
    assert len(rows) == 4 and rows[0]["top1_share_1"] == "1.000000" and rows[1]["episodes"] == "0"
