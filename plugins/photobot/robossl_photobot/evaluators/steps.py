"""Keypoint error per adjustment step over pairs and repeats: the data of Figs 6.8 and 6.9."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from robossl_photobot.adjust import Adjustment
from robossl_photobot.correspondences import Matcher
from robossl_photobot.evaluators.pairs import Pair, run_adjustment

__all__ = ["Setting", "curve_rows", "error_curves"]


@dataclass(frozen=True)
class Setting:
    """One line of a figure: a robust estimator and a number of correspondences."""

    label: str
    estimator: object
    k: int


def error_curves(
    pairs: Sequence[Pair],
    settings: Sequence[Setting],
    matcher: Matcher | None,
    *,
    repeats: int,
    steps: int,
    outlier_rate: float,
    seeds: np.ndarray,
    advance: Callable[[int], None] = lambda n: None,
) -> tuple[dict[str, np.ndarray], dict[str, Adjustment]]:
    """Errors ``(pairs * repeats, steps + 1)`` per setting, and each setting's first run.

    Repeat ``r`` uses ``seeds[r]`` for the estimator and the oracle's draws, the same
    across settings, so settings differ only in what they are.
    """
    curves, examples = {}, {}
    for setting in settings:
        runs = []
        for pair in pairs:
            for r in range(repeats):
                adjustment = run_adjustment(
                    pair,
                    matcher,
                    setting.estimator,
                    k=setting.k,
                    steps=steps,
                    outlier_rate=outlier_rate,
                    seed=int(seeds[r]),
                )
                examples.setdefault(setting.label, adjustment)
                runs.append(_padded(adjustment.errors_px, steps + 1))
                advance(1)
        curves[setting.label] = np.array(runs)
    return curves, examples


def _padded(errors: list[float], length: int) -> np.ndarray:
    return np.array([*errors, *[np.nan] * (length - len(errors))])[:length]


def curve_rows(curves: Mapping[str, np.ndarray], column: str) -> list[dict]:
    """One row per setting and step: mean, std and how many runs it averages."""
    rows = []
    for label, errors in curves.items():
        for step in range(errors.shape[1]):
            values = errors[:, step][np.isfinite(errors[:, step])]
            rows.append(
                {
                    column: label,
                    "step": step,
                    "mean_px": float(values.mean()) if len(values) else float("nan"),
                    "std_px": float(values.std()) if len(values) else float("nan"),
                    "runs": len(values),
                }
            )
    return rows
