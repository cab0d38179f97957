"""Checkpoint files: written atomically, read back with one clear error for a bad file.

``checkpoints/last.ckpt`` is always the latest state of the run (every epoch end, timed
saves, and the moment a SIGTERM or Ctrl-C stops it); ``checkpoints/best.ckpt`` the best epoch
by ``monitor``. Both are written to a temporary file and renamed into place, so a run
killed while saving never leaves a half-written checkpoint behind.
"""

from __future__ import annotations

import os
import signal
import time
from datetime import timedelta
from pathlib import Path
from typing import Any

from lightning.pytorch import LightningModule, Trainer
from lightning.pytorch.callbacks import Checkpoint, ModelCheckpoint
from lightning.pytorch.utilities.exceptions import SIGTERMException

from robossl.errors import ConfigError

__all__ = [
    "BestCheckpoint",
    "LatestCheckpoint",
    "load_weights",
    "read_checkpoint",
    "write_checkpoint",
]


def save_atomically(trainer: Trainer, path: Path) -> None:
    """``trainer.save_checkpoint`` through a temporary file and a rename (rank 0 renames)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    trainer.save_checkpoint(tmp, weights_only=False)
    if trainer.is_global_zero:
        os.replace(tmp, path)


class BestCheckpoint(ModelCheckpoint):
    """``best.ckpt`` by the monitored metric, written atomically."""

    def __init__(self, dirpath: Path, monitor: str, mode: str):
        super().__init__(
            dirpath=dirpath,
            filename="best",
            monitor=monitor,
            mode=mode,
            save_top_k=1,
            save_last=False,
            enable_version_counter=False,
        )

    def _save_checkpoint(self, trainer: Trainer, filepath: str) -> None:
        save_atomically(trainer, Path(filepath))
        self._last_global_step_saved = trainer.global_step
        self._last_checkpoint_saved = filepath


class LatestCheckpoint(Checkpoint):
    """``last.ckpt``: the latest state, whatever the monitored metric did.

    Saved at every training-epoch end (after validation), every ``every_minutes`` of
    training when set, when training ends early (``max_time``, ``max_steps``), and when a
    SIGTERM (Slurm, ``timeout``, preemption) or Ctrl-C stops the run, so a resumed run
    continues where this one stopped. A stop during validation keeps the previous save:
    a state saved there would resume after the epoch's training batches but without their
    epoch-level metrics, leaving a gap in the curves; the resumed run redoes that epoch.
    """

    def __init__(self, dirpath: Path, every_minutes: float | None = None):
        self.path = Path(dirpath) / "last.ckpt"
        self.interval = None if every_minutes is None else timedelta(minutes=every_minutes)
        self._last_save = time.monotonic()
        self._validating = False
        #: ``(epoch, global step)`` of the state in ``last.ckpt`` saved by this process
        self.saved_at: tuple[int, int] | None = None
        self.interrupted_by: signal.Signals | None = None

    def _save(self, trainer: Trainer) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        save_atomically(trainer, self.path)
        self._last_save = time.monotonic()
        self.saved_at = (trainer.current_epoch, trainer.global_step)

    def on_train_batch_end(self, trainer: Trainer, *args: Any, **kwargs: Any) -> None:
        due = self.interval and time.monotonic() - self._last_save >= self.interval.total_seconds()
        if due:
            self._save(trainer)

    def on_validation_start(self, trainer: Trainer, pl_module: LightningModule) -> None:
        self._validating = True

    def on_validation_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        self._validating = False

    def on_train_epoch_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        if not trainer.sanity_checking:
            self._save(trainer)

    def on_train_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        if trainer.global_step and (self.saved_at or (0, -1))[1] != trainer.global_step:
            self._save(trainer)

    def on_exception(self, trainer: Trainer, pl_module: LightningModule, exc: BaseException):
        if not isinstance(exc, SIGTERMException | KeyboardInterrupt):
            return
        self.interrupted_by = signal.SIGTERM if isinstance(exc, SIGTERMException) else signal.SIGINT
        if trainer.global_step and not self._validating:
            self._save(trainer)

    def saved_state(self) -> tuple[int, int] | None:
        """``(epoch, global step)`` held by ``last.ckpt`` now, or None when there is none."""
        if self.saved_at is not None:
            return self.saved_at
        if not self.path.is_file():
            return None
        state = read_checkpoint(self.path)
        return int(state.get("epoch", 0)), int(state.get("global_step", 0))


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """A Lightning checkpoint's contents (tensors only: ``weights_only``).

    Raises:
        ConfigError: the file is missing, truncated or not a checkpoint; one paragraph.
    """
    import pickle

    import torch

    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError, ValueError) as exc:
        raise ConfigError(_unreadable(path, exc)) from exc
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise ConfigError(_unreadable(path, ValueError("it holds no 'state_dict'")))
    return checkpoint


def load_weights(model: Any, path: str | Path) -> dict[str, Any]:
    """Load a checkpoint's weights into ``model``; returns the checkpoint.

    Raises:
        ConfigError: the file is not a checkpoint, or not one of this model.
    """
    checkpoint = read_checkpoint(path)
    try:
        model.on_load_checkpoint(checkpoint)
        model.load_state_dict(checkpoint["state_dict"])
    except (RuntimeError, KeyError, ValueError) as exc:
        raise ConfigError(
            f"Checkpoint {path} does not fit {type(model).__name__}: {type(exc).__name__}: "
            f"{_state_dict_mismatch(exc)}. Is it a checkpoint of this model with these sizes "
            f"and options (compare the run's .hydra/config.yaml with this one's)?"
        ) from exc
    return checkpoint


def write_checkpoint(checkpoint: dict[str, Any], path: str | Path) -> None:
    """Save a checkpoint's contents to ``path`` through a temporary file and a rename.

    For the files the core changes after training (the measurements of
    :mod:`robossl.after_fit`); what Lightning saves goes through :func:`save_atomically`.
    """
    import torch

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(checkpoint, tmp)
    os.replace(tmp, path)


def _state_dict_mismatch(exc: BaseException, limit: int = 400) -> str:
    """torch's multi-line ``load_state_dict`` report on one line, cut to ``limit`` characters.

    Its first line names only the model; the missing, unexpected or mis-shaped keys that
    follow are what tell a user which option differs from the one the checkpoint had.
    """
    text = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _unreadable(path: str | Path, exc: BaseException) -> str:
    import pickle

    if isinstance(exc, pickle.UnpicklingError):
        reason = "its contents are not a saved checkpoint"
    elif isinstance(exc, EOFError):
        reason = "it ends early (truncated)"
    else:
        text = str(exc).strip()
        reason = text.splitlines()[0] if text else type(exc).__name__
    return (
        f"Checkpoint {path} could not be read: {reason}. It is not a Lightning checkpoint, or "
        f"it is truncated or corrupt. Give another .ckpt file (for a resume, "
        f"`checkpoints/best.ckpt` of the same run may still be intact)."
    )
