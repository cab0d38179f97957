"""The Lightning Trainer of a run: its logger, checkpoints and guards, and ``fit`` as run by it.

A training run here behaves as on any cluster: ``last.ckpt`` is the latest state, SIGTERM
or Ctrl-C saves it and ends the process with a non-zero status and a message saying how to
resume, and a resumed run continues the TensorBoard curves where the checkpoint left them.
"""

from __future__ import annotations

import logging
import signal
from pathlib import Path
from typing import Any

from robossl.checkpoints import (
    BestCheckpoint,
    ChecksummedCheckpointIO,
    LatestCheckpoint,
    LoadedCheckpoint,
)
from robossl.errors import ConfigError, RunInterrupted
from robossl.guards import FiniteLossCheck, LogInterval, MonitorCheck
from robossl.options import RunOptions
from robossl.rundir import RunDir
from robossl.validation import check_kwargs

log = logging.getLogger(__name__)

_TIP = "💡 Tip:"  # Lightning's advertisement for its cloud services, printed on every Trainer


class TrainingWatch:
    """The callbacks of one run, and what they saw."""

    def __init__(self, rundir: RunDir, options: RunOptions, resume: LoadedCheckpoint | None):
        self.rundir = rundir
        resumed_at = None if resume is None else (resume.epoch, resume.global_step)
        self.latest = LatestCheckpoint(
            rundir.checkpoints, options.checkpoint_every_minutes, resumed_at
        )
        self.best = (
            BestCheckpoint(rundir.checkpoints, options.monitor, options.monitor_mode)
            if options.monitor
            else None
        )
        self.finite = FiniteLossCheck(options.on_nonfinite)
        guards = [self.finite, LogInterval()]
        if options.monitor:
            guards.append(MonitorCheck(options.monitor))
        self.callbacks = [*guards, *([self.best] if self.best else []), self.latest]

    def fit(self, trainer: Any, model: Any, datamodule: Any, ckpt_path: Path | None) -> None:
        """``trainer.fit``; an interrupted fit raises :class:`~robossl.errors.RunInterrupted`."""
        from lightning.fabric.utilities.exceptions import MisconfigurationException

        try:
            trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
        except SystemExit as exc:  # Lightning ends SIGTERM and Ctrl-C this way
            stopped_by = self.latest.interrupted_by or signal.SIGTERM
            saved = self.latest.saved_state()
            where = (
                f"the latest saved state (epoch {saved[0]}, step {saved[1]}) is in "
                f"{self.latest.path}"
                if saved
                else "no checkpoint was saved (no training step had finished)"
            )
            name = "Ctrl-C" if stopped_by == signal.SIGINT else stopped_by.name
            raise RunInterrupted(
                f"Training was stopped by {name}; {where}. Continue it with "
                f"`robossl resume {self.rundir.path}`.",
                signal=int(stopped_by),
            ) from exc
        except MisconfigurationException as exc:
            raise ConfigError(f"Lightning refused the run: {exc}") from exc

    def best_path(self) -> str:
        """The checkpoint whose weights the evaluators get: the best, else the latest."""
        if self.best is not None and self.best.best_model_path:
            return self.best.best_model_path
        return str(self.latest.path) if self.latest.path.is_file() else ""

    def kept_checkpoints(self) -> list[Path]:
        """The checkpoint files the run holds now: ``best.ckpt`` (when monitored), ``last.ckpt``."""
        paths = [Path(self.best.best_model_path)] if self.best and self.best.best_model_path else []
        return [*paths, self.latest.path] if self.latest.path.is_file() else paths

    def report_divergence(self) -> None:
        """Warn at the end of a run whose training loss became NaN or infinite."""
        if self.finite.first_bad is not None:
            log.warning("%s Its results are in %s.", self.finite.describe(), self.rundir.path)


def make_trainer(
    cfg: Any, options: RunOptions, rundir: RunDir, resume: LoadedCheckpoint | None = None
) -> tuple[Any, TrainingWatch]:
    """The Lightning Trainer of ``cfg.trainer`` with the core's logger, callbacks and
    checksummed checkpoint I/O.

    ``resume`` is the checkpoint ``fit`` continues from, already read: Lightning gets its
    contents instead of reading the file again, and the logger continues its curves.

    Raises:
        ConfigError: a ``trainer.*`` value does not fit the Trainer's argument types, or the
            Trainer refused the combination.
    """
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    _quiet_lightning()
    trainer_args = OmegaConf.to_container(cfg.trainer, resolve=True)
    target = trainer_args.pop("_target_", "lightning.Trainer")
    check_kwargs(_trainer_class(target), trainer_args, "trainer")
    watch = TrainingWatch(rundir, options, resume)
    logger_kwargs: dict[str, Any] = {"save_dir": str(rundir.path)}
    if resume is not None and "TensorBoardLogger" in str(cfg.logger.get("_target_", "")):
        logger_kwargs["purge_step"] = resume.logger_step
    try:
        logger = instantiate(cfg.logger, **logger_kwargs)
        trainer = instantiate(
            cfg.trainer,
            logger=logger,
            callbacks=watch.callbacks,
            plugins=[*_user_plugins(cfg.trainer), ChecksummedCheckpointIO(resume)],
            default_root_dir=str(rundir.path),
        )
    except Exception as exc:
        raise ConfigError(
            f"Building the Trainer from config node 'trainer' failed: {_root_cause(exc)}. "
            f"Check the `trainer.*` overrides (Lightning Trainer arguments)."
        ) from exc
    return trainer, watch


def _user_plugins(trainer_cfg: Any) -> list[Any]:
    """The ``trainer.plugins`` a config gives (precision, environments), kept beside ours."""
    from hydra.utils import instantiate
    from omegaconf import ListConfig

    plugins = trainer_cfg.get("plugins")
    if plugins is None:
        return []
    return list(instantiate(plugins)) if isinstance(plugins, ListConfig) else [instantiate(plugins)]


def _trainer_class(target: str) -> Any:
    from hydra.utils import get_class

    try:
        return get_class(target)
    except Exception as exc:
        raise ConfigError(f"`trainer._target_={target}` is not an importable class: {exc}") from exc


def _root_cause(exc: BaseException) -> str:
    while exc.__cause__ is not None:
        exc = exc.__cause__
    return f"{type(exc).__name__}: {exc}"


class _DropTips(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.getMessage()).startswith(_TIP)


def _quiet_lightning() -> None:
    """Drop Lightning's noise that says nothing about this run.

    Its cloud-service tips (printed once per Trainer, five times a demo), the logging
    interval warning that :class:`~robossl.guards.LogInterval` makes moot, the warning that
    a resumed run's checkpoint folder is not empty, and a torch deprecation inside
    Lightning's own code.
    """
    import warnings

    warnings.filterwarnings("ignore", message=r"The number of training batches .* logging interval")
    warnings.filterwarnings("ignore", message=r".*isinstance\(treespec, LeafSpec\)")
    warnings.filterwarnings("ignore", message=r"Checkpoint directory .* exists and is not empty")
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, _DropTips) for f in logger.filters):
            logger.addFilter(_DropTips())
