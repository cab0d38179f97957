"""What an evaluator needs of a run, declared on its class and checked before training.

An evaluator states what it reads from its context as a class attribute::

    class Placing:
        needs = Needs(model=BCPolicy, simulator=True)

The runner builds the simulator, datamodule, model and every evaluator, then checks each
evaluator's :class:`Needs` against them before ``fit``; a mismatch (a GGIK run asked for a
chapter-3 prediction table) is one paragraph naming both sides, and costs no training.
An evaluator may also define ``check_run(self, parts: RunParts) -> None`` for what an
annotation cannot say (a language target the scene must contain); it runs at the same time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from robossl.errors import ConfigError

__all__ = ["Needs", "RunParts", "check_evaluators", "check_needs"]


@dataclass(frozen=True)
class Needs:
    """The parts of a run an evaluator reads.

    Attributes:
        model: the class (or classes) the run's model must be an instance of; None when the
            evaluator reads no model.
        datamodule: the same for the run's datamodule.
        simulator: whether the evaluator calls the run's simulator.
    """

    model: type | tuple[type, ...] | None = None
    datamodule: type | tuple[type, ...] | None = None
    simulator: bool = False


@dataclass(frozen=True)
class RunParts:
    """The built parts of a run, as the checks see them (before any training)."""

    model: Any = None
    datamodule: Any = None
    simulator: Any = None


_HOW = {
    "model": "a trained model (`model=...` with training, or `ckpt=<path>`)",
    "datamodule": "a dataset (`dataset=...`)",
    "simulator": "a simulator (`simulator=...`)",
}


def check_needs(key: str, evaluator: Any, parts: RunParts) -> None:
    """Refuse an evaluator whose declared needs the run's parts do not meet.

    Raises:
        ConfigError: naming the evaluator, what it needs and what the run has.
    """
    needs = type(evaluator).needs
    for part in ("model", "datamodule"):
        wanted, value = getattr(needs, part), getattr(parts, part)
        if wanted is None:
            continue
        if value is None:
            _refuse(key, evaluator, f"needs {_HOW[part]}; the run has none")
        if not isinstance(value, wanted):
            _refuse(
                key,
                evaluator,
                f"needs a {part} of type {_names(wanted)}; the run's {part} is "
                f"{_name(type(value))}. Select a matching `{_config_key(part)}=...`, or leave "
                f"this evaluator out of `evaluators=[...]`",
            )
    if needs.simulator and parts.simulator is None:
        _refuse(key, evaluator, f"needs {_HOW['simulator']}; the run has none")


def check_evaluators(evaluators: Sequence[tuple[str, Any]], parts: RunParts) -> None:
    """:func:`check_needs` and each evaluator's own ``check_run``, for every evaluator."""
    for key, evaluator in evaluators:
        check_needs(key, evaluator, parts)
        check_run = getattr(evaluator, "check_run", None)
        if check_run is None:
            continue
        try:
            check_run(parts)
        except ConfigError as exc:
            raise ConfigError(
                f"Evaluator `evaluators.{key}` ({_name(type(evaluator))}) cannot run on this "
                f"run: {exc}. Change its options under `evaluators.{key}`."
            ) from exc


def _refuse(key: str, evaluator: Any, why: str) -> None:
    raise ConfigError(f"Evaluator `evaluators.{key}` ({_name(type(evaluator))}) {why}.")


def _config_key(part: str) -> str:
    return "dataset" if part == "datamodule" else part


def _names(wanted: type | tuple[type, ...]) -> str:
    classes = wanted if isinstance(wanted, tuple) else (wanted,)
    return " or ".join(_name(c) for c in classes)


def _name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"
