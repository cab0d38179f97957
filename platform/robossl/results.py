"""A run's results on disk: ``metrics.json`` and ``results.md``, written atomically."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from robossl.io import atomic_write
from robossl.rundir import RunDir, parse_overrides
from robossl.summary import EvaluatorSummary

if TYPE_CHECKING:
    from robossl.claims.rules import Outcome


def write_results(
    rundir: RunDir,
    metrics: Mapping[str, float],
    failed: Iterable[str] = (),
    summaries: Sequence[EvaluatorSummary] = (),
    claims: Sequence[tuple[str, Outcome]] = (),
) -> None:
    """``metrics.json`` (flat floats, NaN as null) and ``results.md``, organised by evaluator,
    with the declared claims the run's metrics decide (``claims``: name and outcome) on top.

    ``metrics.json`` is written last: its presence marks the run as finished.
    """
    clean = {k: (v if math.isfinite(v) else None) for k, v in sorted(metrics.items())}
    text = _markdown(rundir, clean, list(failed), summaries, claims)
    atomic_write(rundir.results_file, text)
    headline = [f"eval/{s.key}/{name}" for s in summaries for name, _, _ in s.headline]
    atomic_write(rundir.headline_file, json.dumps(headline, indent=2) + "\n")
    atomic_write(rundir.metrics_file, json.dumps(clean, indent=2) + "\n")


def _markdown(
    rundir: RunDir,
    metrics: Mapping[str, Any],
    failed: list[str],
    summaries: Sequence[EvaluatorSummary],
    claims: Sequence[tuple[str, Outcome]],
) -> str:
    lines = [f"# Results of {rundir.path}", ""]
    lines += ["Command:", "", "```", " ".join(["robossl", *rundir.overrides()]), "```", ""]
    if failed:
        lines += [f"Failed evaluators: {', '.join(failed)} (see `<evaluator>/error.txt`).", ""]
    if claims:
        lines += ["## Claims this run decides", ""]
        lines += ["On its own (`robossl claims` for all):", ""]
        lines += ["| claim | verdict | ours |", "| --- | --- | --- |"]
        lines += [f"| {name} | {o.verdict} | {o.ours} {o.detail} |" for name, o in claims]
        lines += [""]
    shown: set[str] = set()
    for s in summaries:
        lines += [f"## {s.key}", "", s.caption, ""]
        if s.failed:
            lines += [f"Failed: {s.failed}", ""]
        if s.headline:
            lines += ["| headline metric | value | meaning |", "| --- | --- | --- |"]
            lines += [f"| {n} | {_fmt(v)} | {m or '-'} |" for n, v, m in s.headline]
            lines.append("")
        rest = [n for n in s.metrics if n not in {h[0] for h in s.headline}]
        if rest:
            lines += [
                f"All its metrics (`eval/{s.key}/<name>` in metrics.json); the evaluator's "
                f"tables and figures in `{s.key}/`:",
                "",
                "| metric | value |",
                "| --- | --- |",
            ]
            lines += [f"| {n} | {_fmt(s.metrics[n])} |" for n in rest]
            lines.append("")
        shown |= {f"eval/{s.key}/{n}" for n in s.metrics}
    others = {k: v for k, v in metrics.items() if k not in shown}
    if others:
        lines += ["## Training", "", "Final training and validation metrics.", ""]
        lines += ["| metric | value |", "| --- | --- |"]
        lines += [f"| {k} | {_fmt(v)} |" for k, v in others.items()]
    return "\n".join(lines).rstrip() + "\n"


def _fmt(value: Any) -> str:
    return "nan" if value is None or not math.isfinite(value) else f"{value:.6g}"


def run_hparams(cfg: Any) -> dict[str, Any]:
    """The run's hyper-parameters for TensorBoard's HParams view: what the command line set.

    The swept and overridden keys (and the seed) are the columns a reader compares; every
    default of every config would bury them, and nulls say nothing. Group selections
    (``experiment=ssm/quick``) are kept as the option's name. Booleans are ``true``/``false``
    (TensorBoard shows a boolean as ``1.0000``).
    """
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from robossl.configs import groups

    params: dict[str, Any] = {}
    if HydraConfig.initialized():
        known = groups()
        for override in parse_overrides(list(HydraConfig.get().overrides.task)):
            key = override.key.lstrip("~")
            if key.split(".")[0] in ("hydra", "paths") or key.startswith("~"):
                continue
            if key in known:
                params[key] = override.value
                continue
            value = OmegaConf.select(cfg, key, default=None)
            if OmegaConf.is_config(value):
                value = OmegaConf.to_container(value, resolve=True)
            if value is not None:
                params[key.replace(".", "/")] = _hparam_value(value)
    params.setdefault("seed", cfg.get("seed"))
    return params


def _hparam_value(value: Any) -> Any:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float | str):
        return value
    return str(value)


def log_headline_scalars(writer: Any, headline: Mapping[str, float], step: int) -> None:
    """Each headline evaluator metric as a scalar, so a sweep's runs compare in one chart."""
    for tag, value in headline.items():
        writer.add_scalar(tag, value, step)
    writer.flush()


def log_hparams(
    writer: Any,
    params: Mapping[str, Any],
    columns: Mapping[str, float],
    optimized_metric: str | None,
    metrics: Mapping[str, float],
) -> None:
    """Write TensorBoard's HParams session of the run.

    Only the session (its hyper-parameters and status) is written, no experiment summary:
    TensorBoard takes the first experiment summary it finds for every run in the folder,
    so one chapter's columns would be imposed on the others. Without one it builds the
    columns from all runs: each run's hyper-parameters (those that differ first) and its
    scalars as metrics — the final training curves and the headline evaluator metrics
    (:func:`log_headline_scalars`), plus ``optimized_metric`` when an evaluator made it.
    """
    from torch.utils.tensorboard.summary import hparams

    value = metrics.get(optimized_metric or "", math.nan)
    extra = bool(optimized_metric) and optimized_metric.startswith("eval/")
    if extra and optimized_metric not in columns and math.isfinite(value):
        writer.add_scalar(optimized_metric, value, 0)
    _experiment, start, end = hparams(dict(params), dict(columns))
    file_writer = writer._get_file_writer()  # reopens it: Lightning closes the writer after fit
    file_writer.add_summary(start)
    file_writer.add_summary(end)
    writer.flush()
