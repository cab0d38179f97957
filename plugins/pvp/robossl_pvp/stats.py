"""The statistics every success rate and comparison of this plugin is reported with.

A success rate of ``k`` out of ``n`` rollouts carries its exact (Clopper-Pearson) binomial
95 % interval; two rates from different rollouts are compared by Fisher's exact test, and
paired results (the same seeds or starts under two settings) by the two-sided sign test
over the pairs that differ. Each returns plain floats, so tables print them as they are.
"""

from __future__ import annotations

from collections.abc import Sequence

from scipy import stats

__all__ = ["binomial_interval", "fisher_p", "sign_test_p"]


def binomial_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a success probability; ``(0, 1)`` for no trials."""
    if trials == 0:
        return 0.0, 1.0
    alpha = 1.0 - level
    low = 0.0 if successes == 0 else stats.beta.ppf(alpha / 2, successes, trials - successes + 1)
    high = (
        1.0
        if successes == trials
        else stats.beta.ppf(1 - alpha / 2, successes + 1, trials - successes)
    )
    return float(low), float(high)


def fisher_p(successes_a: int, trials_a: int, successes_b: int, trials_b: int) -> float:
    """Two-sided Fisher exact p-value of two independent success counts."""
    table = [[successes_a, trials_a - successes_a], [successes_b, trials_b - successes_b]]
    return float(stats.fisher_exact(table).pvalue)


def sign_test_p(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided sign test of paired results ``a[i]`` against ``b[i]`` (ties dropped)."""
    if len(a) != len(b):
        raise ValueError(f"sign test needs paired results, got {len(a)} and {len(b)}")
    wins = sum(x > y for x, y in zip(a, b, strict=True))
    losses = sum(x < y for x, y in zip(a, b, strict=True))
    if wins + losses == 0:
        return 1.0
    return float(stats.binomtest(wins, wins + losses).pvalue)
