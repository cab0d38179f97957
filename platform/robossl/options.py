"""The run's own top-level keys (``seed``, ``fit``, ``ckpt``, ...), checked before anything runs."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Literal

from robossl.validation import PositiveFloat, PositiveInt, check_kwargs


@dataclass(frozen=True)
class RunOptions:
    """Top-level keys of ``conf/config.yaml`` that the runner reads (docs/configs.md).

    Attributes:
        seed: seed of everything (data, initialisation, evaluators).
        fit: false runs the evaluators only.
        ckpt: None, ``last`` (resume this run dir) or the path of a checkpoint to evaluate.
        init_weights: a checkpoint whose weights a new training run starts from.
        optimized_metric: the metric returned to sweepers.
        monitor: the metric ``best.ckpt`` tracks (None: keep the latest only).
        monitor_mode: whether a smaller or larger ``monitor`` is better.
        threads: CPU threads of this job, or ``auto`` (see :mod:`robossl.threads`).
        on_nonfinite: what a NaN/inf training loss does: warn, or stop the run.
        checkpoint_every_minutes: also save ``last.ckpt`` this often during an epoch.
        matmul_precision: ``torch.set_float32_matmul_precision`` for the run: ``highest``
            (exact float32), ``high`` (TF32 on GPUs that have it) or ``medium`` (bfloat16).
    """

    seed: int
    fit: bool = True
    ckpt: str | None = None
    init_weights: str | None = None
    optimized_metric: str | None = None
    monitor: str | None = None
    monitor_mode: Literal["min", "max"] = "min"
    threads: PositiveInt | Literal["auto"] = "auto"
    on_nonfinite: Literal["warn", "stop"] = "warn"
    checkpoint_every_minutes: PositiveFloat | None = None
    matmul_precision: Literal["highest", "high", "medium"] = "highest"


def read_options(cfg: Any) -> RunOptions:
    """The top-level keys of ``cfg`` as :class:`RunOptions`.

    Raises:
        ConfigError: a key has a value of the wrong type, naming the key and what it takes.
    """
    values = {f.name: cfg.get(f.name) for f in fields(RunOptions) if f.name in cfg}
    if "seed" not in values:
        values["seed"] = None
    return RunOptions(**check_kwargs(RunOptions, _plain(values), ""))


def _plain(values: dict[str, Any]) -> dict[str, Any]:
    """Paths and numbers the command line gave as other scalar types, spelled as strings."""
    return {
        k: str(v) if k in ("ckpt", "init_weights") and v is not None else v
        for k, v in values.items()
    }
