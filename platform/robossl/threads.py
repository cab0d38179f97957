"""How many CPU threads a run uses: the ``threads`` key, resolved once per job.

Small networks on a shared machine run fastest on few threads: measured on a busy 2-core
machine, ``experiment=ggik/quick`` ran at 1.9-2.2 it/s with one thread and 0.25-0.64 it/s
with torch's default of one per core. ``threads: auto`` therefore leaves one core to data
loading and the rest of the machine, and splits the others between the parallel jobs of a
sweep (``hydra/launcher=joblib hydra.launcher.n_jobs=N``).
"""

from __future__ import annotations

import os

__all__ = [
    "apply_threads",
    "parallel_jobs",
    "resolve_threads",
    "simulation_cores",
    "usable_cores",
]


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask, where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def resolve_threads(setting: int | str, jobs: int = 1, cores: int | None = None) -> int:
    """Threads per job: ``setting`` itself when a number, else ``(cores - 1) // jobs`` (>= 1)."""
    if setting != "auto":
        return int(setting)
    cores = usable_cores() if cores is None else cores
    return max(1, (cores - 1) // max(1, jobs))


def simulation_cores(setting: int | str, jobs: int = 1, cores: int | None = None) -> int:
    """Cores a job's simulation workers may share: ``setting`` itself, else its share of cores.

    Unlike :func:`resolve_threads`, ``auto`` keeps no core back: while workers simulate,
    the job's own process only waits for their episodes.
    """
    if setting != "auto":
        return int(setting)
    cores = usable_cores() if cores is None else cores
    return max(1, cores // max(1, jobs))


def parallel_jobs() -> int:
    """Jobs running side by side on this machine: the joblib launcher's ``n_jobs``, else 1."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return 1
    hydra = HydraConfig.get()
    if str(hydra.mode) != "RunMode.MULTIRUN":
        return 1
    n_jobs = hydra.launcher.get("n_jobs") if "joblib" in str(hydra.launcher.get("_target_")) else 1
    if n_jobs is None or n_jobs == 1:
        return 1
    return usable_cores() if n_jobs < 0 else int(n_jobs)


def apply_threads(threads: int) -> None:
    """Use ``threads`` for torch, the BLAS libraries and processes started from here."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(threads)
    threadpool_limits(threads)
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[name] = str(threads)
