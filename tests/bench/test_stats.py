"""Wilson 95% intervals and the comparison tests against known values."""

import math

import pytest
from force_adapter_bench.stats import (
    fisher_exact,
    holm,
    intervals_overlap,
    mcnemar_exact,
    paired_difference_interval,
    unpaired_difference_interval,
    wilson_interval,
)


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [(0, 10, 0.0, 0.27753), (5, 10, 0.23659, 0.76341), (10, 10, 0.72247, 1.0), (1, 20, 0.00889, 0.23613),
     (40, 50, 0.66962, 0.88756)],
)  # fmt: skip
def test_wilson_interval_matches_known_values(k, n, low, high):
    assert wilson_interval(k, n) == pytest.approx((low, high), abs=1e-5)
    assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0


def test_bad_counts_are_refused_and_overlap_is_inclusive():
    with pytest.raises(ValueError, match="trials must be > 0"):
        wilson_interval(0, 0)
    with pytest.raises(ValueError, match=r"successes must be in \[0, trials=5\], got 6"):
        wilson_interval(6, 5)
    assert intervals_overlap((0.1, 0.3), (0.3, 0.5)) and not intervals_overlap((0.1, 0.29), (0.3, 0.5))


def test_mcnemars_exact_test_is_the_binomial_split_of_the_discordant_episodes():
    assert mcnemar_exact(10, 2) == pytest.approx(2 * (1 + 12 + 66) / 4096)  # 2 P(X <= 2), X ~ B(12, 1/2)
    assert mcnemar_exact(2, 10) == mcnemar_exact(10, 2) and mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(6, 0) == pytest.approx(2 / 64)


def test_the_paired_interval_scales_the_exact_interval_of_the_discordant_split():
    low, high = 0.51586, 0.97914  # Clopper-Pearson 95% of 10 of 12
    assert paired_difference_interval(10, 2, 50) == pytest.approx(((2 * low - 1) * 12 / 50, (2 * high - 1) * 12 / 50),
                                                                  abs=1e-4)  # fmt: skip
    assert paired_difference_interval(0, 0, 50) == (0.0, 0.0)


def test_the_unpaired_tests_are_fishers_and_newcombes():
    assert fisher_exact(25, 50, 10, 50) == pytest.approx(0.0030521, abs=1e-6)
    (l1, u1), (l2, u2) = wilson_interval(25, 50), wilson_interval(10, 50)  # Newcombe's from the two Wilson ones
    expected = (0.3 - math.hypot(0.5 - l1, u2 - 0.2), 0.3 + math.hypot(u1 - 0.5, 0.2 - l2))
    assert unpaired_difference_interval(25, 50, 10, 50) == pytest.approx(expected, abs=1e-6)


def test_holm_adjusts_step_down():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5] and holm([]) == []
