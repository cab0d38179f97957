"""A run's results on disk: ``metrics.json`` and ``results.md``, written atomically."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from robossl.io import atomic_write
from robossl.rundir import RunDir

if TYPE_CHECKING:
    from robossl.claims.rules import Outcome


def write_results(
    rundir: RunDir,
    metrics: Mapping[str, float],
    failed: Iterable[str] = (),
    claims: Sequence[tuple[str, Outcome]] = (),
) -> None:
    """``metrics.json`` (flat floats, NaN as null) and a Markdown summary of the run, with the
    declared claims its metrics decide (``claims``: name and outcome).

    ``metrics.json`` is written last: its presence marks the run as finished.
    """
    clean = {k: (v if math.isfinite(v) else None) for k, v in sorted(metrics.items())}
    atomic_write(rundir.results_file, _markdown(rundir, clean, list(failed), claims))
    atomic_write(rundir.metrics_file, json.dumps(clean, indent=2) + "\n")


def _markdown(
    rundir: RunDir,
    metrics: Mapping[str, Any],
    failed: list[str],
    claims: Sequence[tuple[str, Outcome]],
) -> str:
    lines = [f"# Results of {rundir.path}", ""]
    lines += ["Command:", "", "```", " ".join(["robossl", *rundir.overrides()]), "```", ""]
    if failed:
        lines += [f"Failed evaluators: {', '.join(failed)} (see `<evaluator>/error.txt`).", ""]
    if claims:
        lines += ["Claims this run decides on its own (`robossl claims` for all):", ""]
        lines += ["| claim | verdict | ours |", "| --- | --- | --- |"]
        lines += [f"| {name} | {o.verdict} | {o.ours} {o.detail} |" for name, o in claims]
        lines += [""]
    lines += ["| metric | value |", "| --- | --- |"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in metrics.items()]
    return "\n".join(lines) + "\n"


def _fmt(value: Any) -> str:
    return "nan" if value is None else f"{value:.6g}"


def flat_hparams(cfg: Any) -> dict[str, Any]:
    """The run config as flat ``a/b/c`` scalars for TensorBoard's hparams view."""
    from omegaconf import OmegaConf

    tree = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    tree.pop("hydra", None)
    tree.pop("paths", None)
    flat: dict[str, Any] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, Mapping):
            for key, value in node.items():
                walk(value, f"{prefix}{key}/")
        elif isinstance(node, list):
            flat[prefix[:-1]] = str(node)
        elif node is None or isinstance(node, bool | int | float | str):
            flat[prefix[:-1]] = "null" if node is None else node

    walk(tree, "")
    return flat


def log_hparams(
    writer: Any,
    params: Mapping[str, Any],
    metrics: Mapping[str, float],
    optimized_metric: str | None,
    step: int,
) -> None:
    """Write TensorBoard's hparams session of the run, linked to its headline metrics.

    The headline metrics are the final training/validation metrics (their curves are
    already in the event files) and ``optimized_metric``, logged here as one scalar when
    an evaluator produced it. Every other evaluator metric is in that evaluator's text
    table, not in a single-point chart of its own.
    """
    from torch.utils.tensorboard.summary import hparams

    headline = {k: v for k, v in metrics.items() if not k.startswith("eval/") and math.isfinite(v)}
    value = metrics.get(optimized_metric or "")
    if optimized_metric and value is not None and math.isfinite(value):
        headline[optimized_metric] = value
        if optimized_metric.startswith("eval/"):
            writer.add_scalar(optimized_metric, value, step)
    file_writer = writer._get_file_writer()  # reopens it: Lightning closes the writer after fit
    for summary in hparams(dict(params), headline):
        file_writer.add_summary(summary)
    writer.flush()
