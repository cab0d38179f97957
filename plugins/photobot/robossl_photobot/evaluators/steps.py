"""Keypoint error per adjustment step over pairs and repeats: the data of Figs 6.8 and 6.9."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from robossl_photobot.adjust import Adjustment
from robossl_photobot.evaluators.pairs import Pair, run_adjustment
from robossl_photobot.matchers import Matcher

__all__ = ["Setting", "curve_metrics", "curve_rows", "error_curves", "scene_of_rows"]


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
    noise_px: float = 0.0,
    advance: Callable[[int], None] = lambda n: None,
) -> tuple[dict[str, np.ndarray], dict[str, Adjustment]]:
    """Errors ``(pairs * repeats, steps + 1)`` per setting (pair-major rows: row ``i``
    is pair ``i // repeats``), and each setting's first run.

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
                    noise_px=noise_px,
                )
                examples.setdefault(setting.label, adjustment)
                runs.append(_padded(adjustment.errors_px, steps + 1))
                advance(1)
        curves[setting.label] = np.array(runs)
    return curves, examples


def _padded(errors: list[float], length: int) -> np.ndarray:
    return np.array([*errors, *[np.nan] * (length - len(errors))])[:length]


def scene_of_rows(pairs: Sequence[Pair], repeats: int) -> np.ndarray:
    """The preset of each curve row (pair-major, ``repeats`` rows per pair)."""
    return np.repeat([p.preset for p in pairs], repeats)


def curve_rows(
    curves: Mapping[str, np.ndarray], column: str, scenes: np.ndarray | None = None
) -> list[dict]:
    """One row per scene, setting and step: mean, std and how many runs it averages.

    With ``scenes`` (the preset of each curve row) every scene gets its own rows, as the
    dissertation plots one panel per scene, after the rows over all scenes (``all``).
    """
    groups = [("all", None)]
    if scenes is not None:
        groups += [(s, np.asarray(scenes) == s) for s in dict.fromkeys(scenes)]
    rows = []
    for scene, chosen in groups:
        for label, errors in curves.items():
            part = errors if chosen is None else errors[chosen]
            for step in range(part.shape[1]):
                values = part[:, step][np.isfinite(part[:, step])]
                rows.append(
                    {
                        "scene": scene,
                        column: label,
                        "step": step,
                        "mean_px": float(values.mean()) if len(values) else float("nan"),
                        "std_px": float(values.std()) if len(values) else float("nan"),
                        "runs": len(values),
                    }
                )
    return rows


def curve_metrics(curves: Mapping[str, np.ndarray], scenes: np.ndarray, key) -> dict:
    """Final and best-step mean errors per setting, overall and per scene, and the share of
    runs that end worse than they started (``worse_than_start``: the "fails to converge"
    of section 6.4.2). ``key(label)`` names a setting in the metric keys. The per-scene
    errors are ``scene_final_px/<scene>/<setting>``, apart from ``final_px/<setting>``, so
    that a headline pattern ``final_px/*`` picks the settings, not every scene of each."""
    first = next(iter(curves.values()))
    metrics = {"initial_px": float(np.nanmean(first[:, 0]))}
    for label, errors in curves.items():
        name = key(label)
        metrics[f"final_px/{name}"] = float(np.nanmean(errors[:, -1]))
        metrics[f"best_step_px/{name}"] = float(np.nanmin(np.nanmean(errors, axis=0)))
        metrics[f"worse_than_start/{name}"] = float(np.mean(errors[:, -1] > errors[:, 0]))
        for scene in dict.fromkeys(scenes):
            chosen = np.asarray(scenes) == scene
            metrics[f"scene_final_px/{scene}/{name}"] = float(np.nanmean(errors[chosen, -1]))
    return metrics
