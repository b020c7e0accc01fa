"""Success rates with their Wilson score intervals, and the tests that compare two policies' rates
(paired on shared seeds, or not), through scipy and statsmodels."""

from __future__ import annotations

import math

Z95 = 1.959963984540054  # the standard normal's 97.5% quantile


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95% by default), as (low, high) in [0, 1].

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n successes.
    """
    if trials <= 0:
        raise ValueError(f"trials must be > 0, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, trials={trials}], got {successes}")
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends, not 1e-17
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def intervals_overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """McNemar's exact two-sided test of two policies evaluated on the same seeds: the p-value of the
    split of the discordant episodes (one policy succeeded, the other not) under no difference."""
    from statsmodels.stats.contingency_tables import mcnemar

    return float(mcnemar([[0, only_a], [only_b, 0]], exact=True).pvalue)  # concordant pairs do not enter


def paired_difference_interval(only_a: int, only_b: int, episodes: int) -> tuple[float, float]:
    """95% interval of rate(a) - rate(b) on shared seeds, conditional on the discordant pairs: the exact
    (Clopper-Pearson) interval of a's share of them, scaled by their fraction of the episodes."""
    from scipy.stats import binomtest

    discordant = only_a + only_b
    if discordant == 0:
        return 0.0, 0.0
    share = binomtest(only_a, discordant).proportion_ci(confidence_level=0.95, method="exact")
    scale = discordant / episodes
    return (2 * share.low - 1) * scale, (2 * share.high - 1) * scale


def fisher_exact(a_successes: int, a_episodes: int, b_successes: int, b_episodes: int) -> float:
    """Fisher's exact two-sided test of two success counts from different episodes (no pairing)."""
    from scipy.stats import fisher_exact as fisher

    table = [[a_successes, a_episodes - a_successes], [b_successes, b_episodes - b_successes]]
    return float(fisher(table).pvalue)


def unpaired_difference_interval(
    a_successes: int, a_episodes: int, b_successes: int, b_episodes: int
) -> tuple[float, float]:
    """95% interval of rate(a) - rate(b) for independent samples (Newcombe's hybrid score interval)."""
    from statsmodels.stats.proportion import confint_proportions_2indep

    low, high = confint_proportions_2indep(a_successes, a_episodes, b_successes, b_episodes, method="newcomb")
    return float(low), float(high)


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjustment of a family of p-values (their family-wise error rate)."""
    from statsmodels.stats.multitest import multipletests

    return [float(p) for p in multipletests(p_values, method="holm")[1]] if p_values else []
