"""Wall-clock timing shared by the benchmark scripts (imported from beside them)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(fn: Callable[[], object], repeats: int, warmup: int = 0) -> float:
    """Fastest wall time of ``repeats`` calls of ``fn`` in seconds, after ``warmup`` untimed calls.

    The minimum, not the mean: on a shared machine other jobs only ever add time.
    """
    for _ in range(warmup):
        fn()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best
