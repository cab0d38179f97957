"""Error statistics in the layout of Tables 4.1-4.4 (written with ``robossl.evaluation``).

The dissertation's tables read, per problem, the mean, minimum and maximum error over the
kept samples; the columns are then the mean over problems of each (``mean``, ``min``,
``max``) and the first and third quartiles over problems of the per-problem mean (``Q1``,
``Q3``). Positions are in millimetres, rotations in degrees.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

from robossl.errors import ConfigError

STATS = ("mean", "min", "max", "q1", "q3")
_HEADERS = {"mean": "mean", "min": "min", "max": "max", "q1": "Q1", "q3": "Q3"}


def error_stats(err: torch.Tensor) -> dict[str, float]:
    """Table statistics of errors ``(P, M)`` (P problems, M kept samples each).

    Returns:
        ``mean``, ``min``, ``max``: means over problems of the per-problem mean, min and max;
        ``q1``, ``q3``: quartiles over problems of the per-problem mean (linear interpolation).
    """
    if err.ndim != 2 or err.numel() == 0:
        raise ConfigError(f"errors must have shape (problems, samples), got {tuple(err.shape)}")
    err = err.to(torch.float64)
    per_mean = err.mean(1)
    q = torch.quantile(per_mean, torch.tensor([0.25, 0.75], dtype=torch.float64))
    return {
        "mean": float(per_mean.mean()),
        "min": float(err.min(1).values.mean()),
        "max": float(err.max(1).values.mean()),
        "q1": float(q[0]),
        "q3": float(q[1]),
    }


def accuracy_stats(
    pos_err: torch.Tensor, rot_err: torch.Tensor, pos_tol_mm: float, rot_tol_deg: float
) -> dict[str, float]:
    """One table row: position (mm) and rotation (deg) statistics, and success rates.

    Args:
        pos_err: ``(P, M)`` position errors in metres.
        rot_err: ``(P, M)`` rotation errors in radians.
        pos_tol_mm, rot_tol_deg: a sample succeeds when both errors are within these.

    Returns:
        ``pos_err_mm_<stat>``, ``rot_err_deg_<stat>`` for each of :data:`STATS`,
        ``success_rate`` (share of problems whose best sample succeeds) and
        ``sample_success_rate`` (share of all kept samples that succeed).
    """
    pos_mm, rot_deg = pos_err * 1000.0, torch.rad2deg(rot_err)
    row = {f"pos_err_mm_{k}": v for k, v in error_stats(pos_mm).items()}
    row.update({f"rot_err_deg_{k}": v for k, v in error_stats(rot_deg).items()})
    ok = (pos_mm <= pos_tol_mm) & (rot_deg <= rot_tol_deg)
    row["success_rate"] = float(ok.any(1).double().mean())
    row["sample_success_rate"] = float(ok.double().mean())
    return row


def table_row(label: str, stats: Mapping[str, float], extra: Mapping[str, Any] = ()) -> dict:
    """A row in the dissertation's column order: label, position stats, rotation stats, rest."""
    row: dict[str, Any] = {"robot": label, **dict(extra)}
    for unit in ("pos_err_mm", "rot_err_deg"):
        for k in STATS:
            row[f"{unit}_{_HEADERS[k]}"] = stats[f"{unit}_{k}"]
    for k in ("success_rate", "sample_success_rate"):
        if k in stats:
            row[k] = stats[k]
    return row
