"""The optional ``after_fit`` hook: a model measures its trained weights, the core saves it.

Some models need a quantity that training does not produce but that depends on the final
weights and is measured over data: SSM's ``Lbar_train`` (eq. 3.20, the mean reconstruction
error over the whole training set), a BatchNorm re-estimate, a temperature fit. A model
class that defines ``after_fit(self, datamodule) -> None`` (:class:`MeasuresAfterFit`) gets
it called by the runner once ``fit`` has returned, before any evaluator, once for each
checkpoint the run kept (``best.ckpt``, ``last.ckpt``) with that checkpoint's weights
loaded. What the hook changed in the model's state dict (typically a buffer) is written
back into that checkpoint by the core, so the evaluators, a later ``ckpt=<path>``
evaluation and a resumed run all see the measured value. The model never writes files.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import torch

from robossl.checkpoints import load_weights, write_checkpoint

__all__ = ["MeasuresAfterFit", "measure_after_fit"]

log = logging.getLogger(__name__)


@runtime_checkable
class MeasuresAfterFit(Protocol):
    """A model with a measurement of its trained weights (see the module docstring)."""

    def after_fit(self, datamodule: Any) -> None:
        """Measure the loaded weights over ``datamodule`` and keep the result in the state dict."""


def measure_after_fit(
    model: MeasuresAfterFit,
    datamodule: Any,
    checkpoints: Sequence[Path],
    final: Path,
    write: bool,
) -> None:
    """Run ``model.after_fit`` on the weights of each of ``checkpoints`` and save the result.

    Files holding the same weights are measured once. ``final`` (one of ``checkpoints``,
    the file whose weights the evaluators get) goes last, so the model ends with its weights
    and their measurement. ``write`` is false on the ranks other than 0 of a multi-process
    run, which measure but leave the files to rank 0.
    """
    order = [path for path in checkpoints if path != final] + [final]
    measured: list[tuple[dict[str, Any], dict[str, Any]]] = []
    for path in order:
        checkpoint = load_weights(model, path)
        trained = checkpoint["state_dict"]
        state = next((after for before, after in measured if _equal(before, trained)), None)
        if state is None:
            model.after_fit(datamodule)
            state = {key: value.detach().cpu().clone() for key, value in model.state_dict().items()}
            measured.append((trained, state))
        else:
            model.load_state_dict(state)
        if write:
            write_checkpoint({**checkpoint, "state_dict": state}, path)
        log.info("%s.after_fit measured the weights of %s", type(model).__name__, path)


def _equal(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two state dicts hold the same tensors, bit for bit, under the same names.

    Bitwise, not ``torch.equal``: a buffer not measured yet is often NaN, and NaN != NaN.
    """
    return a.keys() == b.keys() and all(_same_bits(a[key], b[key]) for key in a)


def _same_bits(a: torch.Tensor, b: torch.Tensor) -> bool:
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    bits = [t.detach().cpu().contiguous().reshape(-1).view(torch.uint8) for t in (a, b)]
    return torch.equal(*bits)
