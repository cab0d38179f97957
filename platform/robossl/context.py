"""What an evaluator receives: everything about the finished run, read-only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from robossl.sim import SimulatorSpec


@dataclass(frozen=True)
class EvalContext:
    """The run as an evaluator sees it.

    Attributes:
        cfg: the composed run config (an omegaconf ``DictConfig``).
        model: the trained (best or last checkpoint) model, or None for ``fit: false``
            runs without a model.
        datamodule: the run's ``LightningDataModule``, or None.
        simulator: the run's :class:`~robossl.sim.SimulatorSpec` (each call returns a fresh
            ``dm_env.Environment``), or None.
        trainer: the Lightning ``Trainer`` of the run (for ``trainer.test`` / device).
        output_dir: this evaluator's own folder inside the run dir (created).
        log: a TensorBoard ``SummaryWriter``; tags under ``eval/<key>/`` by convention.
        seed: the run seed; evaluators seed their own randomness from it.
        key: the evaluator's key under ``evaluators`` (its metric prefix).
        device: the device ``model`` is on (in eval mode); None without a model.
    """

    cfg: Any
    model: Any
    datamodule: Any
    simulator: SimulatorSpec | None
    trainer: Any
    output_dir: Path
    log: Any
    seed: int
    key: str = ""
    device: Any = None
