"""Paired tests of one photo against another on the same pairs, and binomial intervals.

A view-adjustment claim ("the adjusted photo is closer to the reference than the
suggestion-only view") is paired: both photos are of the same reference and scene. So it is
judged by the sign test (how many pairs improved, two-sided binomial p) and by Wilcoxon's
signed-rank test on the differences; with a handful of pairs neither can reach 0.05, and
the verdict then says "unresolved".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["binomial_interval", "paired_test"]


def paired_test(before: Sequence[float], after: Sequence[float], alpha: float = 0.05) -> dict:
    """``after`` against ``before`` (smaller is better), over the pairs where both are finite.

    Returns ``pairs``, ``better`` / ``worse`` / ``ties`` counts, ``sign_p`` (two-sided
    binomial on better vs worse), ``wilcoxon_p`` (NaN with fewer than two non-zero
    differences) and ``verdict``: ``better``, ``worse`` or ``unresolved`` at ``alpha`` by
    the sign test.
    """
    from scipy.stats import binomtest, wilcoxon

    a, b = np.asarray(before, float), np.asarray(after, float)
    keep = np.isfinite(a) & np.isfinite(b)
    diff = b[keep] - a[keep]
    better, worse = int((diff < 0).sum()), int((diff > 0).sum())
    sign_p = binomtest(better, better + worse).pvalue if better + worse else float("nan")
    nonzero = diff[diff != 0]
    wilcoxon_p = float(wilcoxon(nonzero).pvalue) if len(nonzero) >= 2 else float("nan")
    verdict = "unresolved"
    if np.isfinite(sign_p) and sign_p < alpha:
        verdict = "better" if better > worse else "worse"
    return {
        "pairs": int(keep.sum()),
        "better": better,
        "worse": worse,
        "ties": int(keep.sum()) - better - worse,
        "sign_p": float(sign_p),
        "wilcoxon_p": wilcoxon_p,
        "verdict": verdict,
    }


def binomial_interval(successes: int, trials: int) -> tuple[float, float]:
    """The exact (Clopper-Pearson) 95 % interval of a success rate; NaNs without trials."""
    from scipy.stats import binomtest

    if trials == 0:
        return float("nan"), float("nan")
    ci = binomtest(successes, trials).proportion_ci(0.95, method="exact")
    return float(ci.low), float(ci.high)
