"""The tests every comparison of the project carries: binomial intervals and paired tests.

Evaluators, write-ups and the claims registry (:mod:`robossl.claims`) report a success rate
with its exact 95 % interval, compare two rates by their difference's interval or Fisher's
exact test, and compare paired results (same seeds, same starts, same settings) by a sign or
Wilcoxon signed-rank test over the pairs that differ. One module, so a p-value means the same
thing in every chapter. Everything returns plain floats.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "SignTest",
    "binomial_interval",
    "fisher_p",
    "paired_p",
    "rate_difference_interval",
    "sign_test",
    "wilson_interval",
]


def binomial_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a success probability; ``(0, 1)`` for no trials."""
    if trials == 0:
        return 0.0, 1.0
    from scipy.stats import binomtest

    ci = binomtest(successes, trials).proportion_ci(level, method="exact")
    return float(ci.low), float(ci.high)


def wilson_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson's score interval of a success probability; ``(0, 1)`` for no trials."""
    if trials == 0:
        return 0.0, 1.0
    from scipy.stats import binomtest

    ci = binomtest(successes, trials).proportion_ci(level, method="wilson")
    return float(ci.low), float(ci.high)


def rate_difference_interval(k1: int, n1: int, k2: int, n2: int) -> tuple[float, float]:
    """Newcombe's hybrid score interval (his method 10) of ``k1/n1 - k2/n2`` (95 %)."""
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson_interval(k1, n1)
    l2, u2 = wilson_interval(k2, n2)
    d = p1 - p2
    return d - math.hypot(p1 - l1, u2 - p2), d + math.hypot(u1 - p1, p2 - l2)


def fisher_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher exact p-value of two independent success counts."""
    from scipy.stats import fisher_exact

    return float(fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue)


@dataclass(frozen=True)
class SignTest:
    """A sign test of paired ``a`` against ``b``: how many pairs favour each side, the ties, and
    the exact two-sided p-value over the pairs that differ (1.0 when all are tied)."""

    pairs: int
    a_lower: int
    b_lower: int
    ties: int
    p: float


def sign_test(a: Sequence[float], b: Sequence[float]) -> SignTest:
    """Exact two-sided sign test of paired results ``a[i]`` against ``b[i]`` (ties dropped).

    Raises:
        ValueError: ``a`` and ``b`` differ in length (they are not pairs).
    """
    if len(a) != len(b):
        raise ValueError(f"a sign test needs paired results, got {len(a)} and {len(b)}")
    lower = sum(x < y for x, y in zip(a, b, strict=True))
    higher = sum(x > y for x, y in zip(a, b, strict=True))
    return SignTest(len(a), lower, higher, len(a) - lower - higher, paired_p(a, b, "two-sided"))


def paired_p(
    a: Sequence[float],
    b: Sequence[float],
    alternative: Literal["less", "greater", "two-sided"] = "two-sided",
    method: Literal["sign", "wilcoxon"] = "sign",
) -> float:
    """p-value of "``a`` is ``alternative`` than ``b``" over the pairs (ties dropped, as both
    tests do); 1.0 when every pair is tied."""
    from scipy.stats import binomtest, wilcoxon

    if len(a) != len(b):
        raise ValueError(f"a paired test needs paired results, got {len(a)} and {len(b)}")
    diffs = [x - y for x, y in zip(a, b, strict=True) if x != y]
    if not diffs:
        return 1.0
    if method == "wilcoxon":
        return float(wilcoxon(diffs, alternative=alternative).pvalue)
    below = sum(d < 0 for d in diffs)
    if alternative == "less":
        return float(binomtest(below, len(diffs), 0.5, alternative="greater").pvalue)
    if alternative == "greater":
        return float(binomtest(below, len(diffs), 0.5, alternative="less").pvalue)
    return float(binomtest(below, len(diffs), 0.5).pvalue)
