"""The tests the PvP write-up's comparisons carry: paired sign tests and binomial intervals."""

from __future__ import annotations

from collections.abc import Sequence

from scipy import stats

__all__ = ["binomial_interval", "paired_sign_test"]


def paired_sign_test(a: Sequence[float], b: Sequence[float]) -> dict:
    """Exact two-sided sign test of paired counts ``a`` against ``b`` (ties dropped).

    Returns the pairs, how many favour each side (``a_lower``: ``a`` smaller), the ties and
    ``p_sign``; 1.0 when every pair is tied (nothing to tell them apart).
    """
    if len(a) != len(b):
        raise ValueError(f"paired samples of different lengths: {len(a)} and {len(b)}")
    lower = sum(x < y for x, y in zip(a, b, strict=True))
    higher = sum(x > y for x, y in zip(a, b, strict=True))
    p = stats.binomtest(lower, lower + higher).pvalue if lower + higher else 1.0
    return {
        "pairs": len(a),
        "a_lower": lower,
        "b_lower": higher,
        "ties": len(a) - lower - higher,
        "p_sign": float(p),
    }


def binomial_interval(successes: int, trials: int) -> tuple[float, float]:
    """Clopper-Pearson 95 % interval of a rate of ``successes`` in ``trials``."""
    if trials == 0:
        return 0.0, 1.0
    interval = stats.binomtest(successes, trials).proportion_ci(0.95, method="exact")
    return float(interval.low), float(interval.high)
