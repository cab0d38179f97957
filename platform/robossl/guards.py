"""Callbacks that catch a run's mistakes while it trains, as early as they can be seen.

- :class:`MonitorCheck`: a ``monitor`` name the model never logs fails after the sanity
  check (before the first training step), with the names it does log.
- :class:`FiniteLossCheck`: a training loss that turns NaN or infinite is reported once,
  and stops the run when ``on_nonfinite=stop``.
- :class:`LogInterval`: runs with fewer training batches per epoch than
  ``trainer.log_every_n_steps`` still get a point of their training curves every epoch.
"""

from __future__ import annotations

import difflib
import logging
import math
from typing import Any

from lightning.pytorch import Callback, LightningModule, Trainer

from robossl.errors import ConfigError, RunDiverged

log = logging.getLogger(__name__)

__all__ = ["FiniteLossCheck", "LogInterval", "MonitorCheck"]


class MonitorCheck(Callback):
    """Fail fast when ``monitor`` is not among the metrics the model logs.

    After the sanity check every validation metric has been logged once, and after the
    first training epoch every training metric: a ``monitor`` under a prefix the model
    logs (``val/``) but missing from those names is a typo.
    """

    def __init__(self, monitor: str):
        self.monitor = monitor

    def on_sanity_check_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        self._check(set(trainer.callback_metrics))

    def on_train_epoch_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        self._check(set(trainer.callback_metrics))

    def _check(self, logged: set[str]) -> None:
        prefix = self.monitor.partition("/")[0] + "/"
        if self.monitor not in logged and any(name.startswith(prefix) for name in logged):
            self._fail(logged)

    def _fail(self, logged: set[str]) -> None:
        close = difflib.get_close_matches(self.monitor, sorted(logged), n=3, cutoff=0.5)
        hint = f" Did you mean {' or '.join(f'`monitor={c}`' for c in close)}?" if close else ""
        raise ConfigError(
            f"`monitor={self.monitor}` is not a metric this model logs.{hint} It logs: "
            f"{', '.join(sorted(logged)) or '(nothing yet)'}. Set `monitor=null` to keep only "
            f"the latest checkpoint."
        )


class FiniteLossCheck(Callback):
    """Report a NaN or infinite training loss once; raise :class:`RunDiverged` on ``stop``."""

    def __init__(self, action: str = "warn"):
        self.action = action
        self.first_bad: tuple[int, int, float] | None = None  # (epoch, step, value)

    def on_train_batch_end(
        self, trainer: Trainer, pl_module: LightningModule, outputs: Any, *args: Any
    ) -> None:
        loss = outputs.get("loss") if isinstance(outputs, dict) else outputs
        if loss is None or self.first_bad is not None:
            return
        value = float(loss.detach()) if hasattr(loss, "detach") else float(loss)
        if math.isfinite(value):
            return
        self.first_bad = (trainer.current_epoch, trainer.global_step, value)
        message = self.describe()
        if self.action == "stop":
            raise RunDiverged(message)
        log.warning("%s The run goes on (`on_nonfinite=stop` stops it here).", message)

    def describe(self) -> str:
        """One sentence on where the loss diverged ("" when it never did)."""
        if self.first_bad is None:
            return ""
        epoch, step, value = self.first_bad
        return (
            f"The training loss is {value} at epoch {epoch}, step {step}: the run diverged. "
            f"Lower the learning rate (e.g. `model.lr`), or use `trainer.gradient_clip_val`, "
            f"`trainer.detect_anomaly=true` to find the operation that produced it."
        )


class LogInterval(Callback):
    """Clamp ``log_every_n_steps`` to the batches per epoch, so short epochs log each epoch."""

    def on_train_start(self, trainer: Trainer, pl_module: LightningModule) -> None:
        batches = trainer.num_training_batches
        if isinstance(batches, int) and 0 < batches < trainer.log_every_n_steps:
            trainer.log_every_n_steps = batches
