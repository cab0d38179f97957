"""Wall-clock timing shared by the benchmark scripts (imported from beside them)."""

from __future__ import annotations

import time
from collections.abc import Callable

import torch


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


def matmul_peak(repeats: int = 30) -> float:
    """GFLOP/s of a 1024x1024 fp32 matmul: what this core's BLAS reaches on dense work.

    Best of many short (~10 ms) calls, so that one of them falls in a window where the
    shared core is not taken by another job. Scripts measure it at the start and the end of
    their run and take the higher as the peak their shares are of.
    """
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    return 2 * 1024**3 / best_time(lambda: a @ b, repeats, warmup=1) / 1e9
