"""The run's TensorBoard logger: Lightning's, without the ``epoch`` counter as a chart.

Lightning logs the epoch number as a scalar at every logging step; TensorBoard sorts it
first, so a run's dashboard opened on a staircase instead of its training curves. The
epoch is in every checkpoint and in the progress bar; the curves are what a reader wants.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lightning.pytorch.loggers import TensorBoardLogger

__all__ = ["RunLogger"]


class RunLogger(TensorBoardLogger):
    """``TensorBoardLogger`` that drops Lightning's ``epoch`` scalar."""

    def log_metrics(self, metrics: Mapping[str, Any], step: int | None = None) -> None:
        kept = {k: v for k, v in metrics.items() if k != "epoch"}
        if kept:
            super().log_metrics(kept, step)
