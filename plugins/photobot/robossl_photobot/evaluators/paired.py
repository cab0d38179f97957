"""Paired tests of one photo against another on the same pairs, as view-match tables show them.

A view-adjustment claim ("the adjusted photo is closer to the reference than the
suggestion-only view") is paired: both photos are of the same reference and scene. So it is
judged by the sign test (how many pairs improved, two-sided) and Wilcoxon's signed-rank test
on the differences, both from the project's :mod:`robossl.stats`; with a handful of pairs
neither can reach 0.05, and the verdict then says "unresolved".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robossl.stats import paired_p, sign_test

__all__ = ["paired_test"]


def paired_test(before: Sequence[float], after: Sequence[float], alpha: float = 0.05) -> dict:
    """``after`` against ``before`` (smaller is better), over the pairs where both are finite.

    Returns ``pairs``, ``better`` / ``worse`` / ``ties`` counts, ``sign_p`` (two-sided, 1.0
    when every pair ties), ``wilcoxon_p`` (NaN with fewer than two differing pairs) and
    ``verdict``: ``better``, ``worse`` or ``unresolved`` at ``alpha`` by the sign test.
    """
    a, b = np.asarray(before, float), np.asarray(after, float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep].tolist(), b[keep].tolist()
    test = sign_test(b, a)  # a_lower: pairs where the final photo scores lower (better)
    better, worse = test.a_lower, test.b_lower
    differing = better + worse
    wilcoxon_p = paired_p(b, a, method="wilcoxon") if differing >= 2 else float("nan")
    verdict = "unresolved"
    if test.p < alpha:
        verdict = "better" if better > worse else "worse"
    return {
        "pairs": test.pairs,
        "better": better,
        "worse": worse,
        "ties": test.ties,
        "sign_p": test.p,
        "wilcoxon_p": wilcoxon_p,
        "verdict": verdict,
    }
