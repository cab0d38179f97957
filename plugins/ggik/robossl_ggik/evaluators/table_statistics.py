"""Error statistics in the layout of Tables 4.1-4.4 (written with ``robossl.evaluation``).

Two variants are reported side by side, under different keys:

* **Ours** (keys ``<unit>_<stat>``, table columns ``mean min max Q1 Q3``; unchanged): over
  all kept samples, per problem the mean, minimum and maximum error; the columns are the mean
  over problems of each (``mean``, ``min``, ``max``) and the first and third quartiles *over
  problems of the per-problem mean* (``Q1``, ``Q3``).
* **The authors'** (keys ``<unit>_authors_<stat>``, columns ``authors_mean ... authors_Q3``),
  as the authors' ``experiments/experiment_accuracy/table.py`` computes its accuracy
  tables: first the top 1 % of samples is dropped, i.e. every sample whose position error
  exceeds the 0.99 quantile of all position errors, or whose rotation error exceeds the 0.99
  quantile of all rotation errors (both quantiles taken over all samples before either drop, linear
  interpolation); then, per problem over its remaining samples, the mean, min, max and first
  and third quartiles, and each column is the *mean over problems* of that per-problem value
  (so ``Q1``/``Q3`` are means of per-problem quartiles). A problem left with no sample is
  skipped, as pandas' groupby does. ``authors_kept`` is the share of samples kept. The
  authors' script takes the 0.99 quantiles over its whole results file (all robots of the
  run); here they are taken over the errors passed in, which is the same for one robot and for
  the pooled ``all`` row, and per robot for the per-robot rows of a multi-robot run.

Success rates use all samples in both variants. Positions are in millimetres, rotations in
degrees.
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


def authors_keep_mask(*errs: torch.Tensor, top: float = 0.01) -> torch.Tensor:
    """Samples the authors' table script keeps: none of ``errs`` above its ``1 - top`` quantile.

    Each quantile is over all entries of that error array (linear interpolation, as pandas);
    a sample is dropped when any of its errors is strictly above its quantile.
    """
    keep = torch.ones(errs[0].shape, dtype=torch.bool, device=errs[0].device)
    for err in errs:
        err = err.to(torch.float64)
        keep &= err <= torch.quantile(err.flatten(), 1.0 - top)
    return keep


def authors_error_stats(err: torch.Tensor, keep: torch.Tensor) -> dict[str, float]:
    """The authors' table statistics of errors ``(P, M)`` over the samples where ``keep``.

    Returns:
        ``mean``, ``min``, ``max``, ``q1``, ``q3``: per problem over its kept samples, then the
        mean over the problems with at least one kept sample.
    """
    if err.ndim != 2 or err.numel() == 0 or keep.shape != err.shape:
        raise ConfigError(f"errors must have shape (problems, samples), got {tuple(err.shape)}")
    err = err.to(torch.float64)
    rows = keep.any(1)
    err, keep = err[rows], keep[rows]
    nan = torch.full_like(err, float("nan"))
    masked = torch.where(keep, err, nan)
    q = torch.nanquantile(masked, torch.tensor([0.25, 0.75], dtype=torch.float64), dim=1)
    inf = torch.full_like(err, float("inf"))
    return {
        "mean": float(masked.nanmean(1).mean()),
        "min": float(torch.where(keep, err, inf).min(1).values.mean()),
        "max": float(torch.where(keep, err, -inf).max(1).values.mean()),
        "q1": float(q[0].mean()),
        "q3": float(q[1].mean()),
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
        ``pos_err_mm_<stat>``, ``rot_err_deg_<stat>`` for each of :data:`STATS` (ours),
        ``pos_err_mm_authors_<stat>``, ``rot_err_deg_authors_<stat>`` (the authors' variant,
        see the module docstring), ``authors_kept`` (its share of kept samples),
        ``success_rate`` (share of problems whose best sample succeeds) and
        ``sample_success_rate`` (share of all kept samples that succeed).
    """
    pos_mm, rot_deg = pos_err * 1000.0, torch.rad2deg(rot_err)
    row = {f"pos_err_mm_{k}": v for k, v in error_stats(pos_mm).items()}
    row.update({f"rot_err_deg_{k}": v for k, v in error_stats(rot_deg).items()})
    keep = authors_keep_mask(pos_mm, rot_deg)
    for unit, err in (("pos_err_mm", pos_mm), ("rot_err_deg", rot_deg)):
        row.update({f"{unit}_authors_{k}": v for k, v in authors_error_stats(err, keep).items()})
    row["authors_kept"] = float(keep.double().mean())
    ok = within_tolerance(pos_err, rot_err, pos_tol_mm, rot_tol_deg)
    row["success_rate"] = float(ok.any(1).double().mean())
    row["sample_success_rate"] = float(ok.double().mean())
    return row


def within_tolerance(
    pos_err: torch.Tensor, rot_err: torch.Tensor, pos_tol_mm: float, rot_tol_deg: float
) -> torch.Tensor:
    """Which samples succeed: both errors (metres, radians) within the tolerances."""
    return (pos_err * 1000.0 <= pos_tol_mm) & (torch.rad2deg(rot_err) <= rot_tol_deg)


def table_row(label: str, stats: Mapping[str, float], extra: Mapping[str, Any] = ()) -> dict:
    """A row in the dissertation's column order: label, position stats, rotation stats, rest.

    Our statistics come first (``pos_err_mm_mean`` ... ``rot_err_deg_Q3``), then, where
    ``stats`` has them, the authors' (``pos_err_mm_authors_mean`` ... ``authors_kept``).
    """
    row: dict[str, Any] = {"robot": label, **dict(extra)}
    for variant in ("", "authors_"):
        for unit in ("pos_err_mm", "rot_err_deg"):
            for k in STATS:
                key = f"{unit}_{variant}{k}"
                if not variant or key in stats:  # ours required, the authors' where given
                    row[f"{unit}_{variant}{_HEADERS[k]}"] = stats[key]
    for k in ("authors_kept", "success_rate", "sample_success_rate"):
        if k in stats:
            row[k] = stats[k]
    return row


def paired_counts(ours: torch.Tensor, theirs: torch.Tensor, prefix: str) -> dict[str, float]:
    """Per problem, whether ``ours`` or ``theirs`` (one score per problem, lower is better) wins:
    the counts a sign test over problems reads (ties, equal scores, in neither), so a claim
    that one method beats another is tested paired by goal, not on two means."""
    ahead = int((ours < theirs).sum())
    behind = int((ours > theirs).sum())
    return {
        f"{prefix}problems_ahead": float(ahead),
        f"{prefix}problems_behind": float(behind),
        f"{prefix}problems_decided": float(ahead + behind),
    }
