"""The benchmark scripts' toolkit: wall-clock timings and a matmul baseline, in one run.

A benchmark (the core's in ``benchmarks/``, a chapter's in ``plugins/<name>/benchmarks/``)
prints each figure side by side with a baseline measured in the same run on the same machine,
so the ratio holds when a shared machine inflates absolute times. Scripts import it as
``from robossl.benchmarking import best_time, device_sync, matmul_peak``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import torch


def best_time(
    fn: Callable[[], object],
    repeats: int,
    warmup: int = 0,
    sync: Callable[[], None] | None = None,
) -> float:
    """Fastest wall time of ``repeats`` calls of ``fn`` in seconds, after ``warmup`` untimed calls.

    The minimum, not the mean: on a shared machine other jobs only ever add time. ``sync``
    (``torch.cuda.synchronize`` on a GPU) waits for queued kernels before each clock read,
    so a call is timed to its last kernel, not to its last launch.
    """
    sync = sync or (lambda: None)
    for _ in range(warmup):
        fn()
    best = float("inf")
    for _ in range(repeats):
        sync()
        start = time.perf_counter()
        fn()
        sync()
        best = min(best, time.perf_counter() - start)
    return best


def device_sync(device: torch.device) -> Callable[[], None] | None:
    """What :func:`best_time` must call to time work queued on ``device`` (None on a CPU)."""
    return torch.cuda.synchronize if device.type == "cuda" else None


def matmul_peak(repeats: int = 30, device: torch.device | str = "cpu") -> float:
    """GFLOP/s of a square fp32 matmul: what this core's BLAS (or this GPU) reaches on dense work.

    1024x1024 on a CPU, 8192x8192 on a GPU (a smaller one does not fill it), at the run's
    ``torch.get_float32_matmul_precision``. Best of many short calls, so that one of them
    falls in a window where the shared core is not taken by another job. Scripts measure it
    at the start and the end of their run and take the higher as the peak their shares are of.
    """
    device = torch.device(device)
    n = 8192 if device.type == "cuda" else 1024
    a, b = torch.randn(n, n, device=device), torch.randn(n, n, device=device)
    seconds = best_time(lambda: a @ b, repeats, warmup=1, sync=device_sync(device))
    return 2 * n**3 / seconds / 1e9
