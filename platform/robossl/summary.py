"""What a run found, per evaluator: its caption and its headline numbers, with their meaning.

An evaluator says what it shows and which of its metrics a reader looks at first::

    class Placing:
        caption = "Placing success of the trained policy from clearance poses (Table 5.1)."
        headline = {
            "success_rate": "episodes placed, fraction",
            "random/success_rate": "the same episodes with random actions (baseline)",
        }

``headline`` keys are metric names or ``fnmatch`` patterns (``*/clean/psnr``); an
evaluator without them is described by its docstring's first sentence and its first
metrics. The console summary, ``results.md``, TensorBoard's HParams metric columns and its
headline scalars all come from this one description.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from robossl.claims.rules import Outcome

__all__ = ["EvaluatorSummary", "console_summary", "summarise"]

#: headline metrics shown per evaluator when it names none
DEFAULT_HEADLINES = 3
#: most headline metrics per evaluator, so the summary stays a screen
MAX_HEADLINES = 6


@dataclass(frozen=True)
class EvaluatorSummary:
    """One evaluator's part of the run's summary.

    Attributes:
        key: its key under ``evaluators`` (metrics are ``eval/<key>/<name>``).
        caption: one sentence on what it measures.
        headline: ``(metric name, value, meaning)`` of the few numbers to read first.
        metrics: all its metrics.
        failed: the failure's one-line message when it raised ("" when it ran).
    """

    key: str
    caption: str
    headline: tuple[tuple[str, float, str], ...]
    metrics: Mapping[str, float]
    failed: str = ""


def summarise(
    key: str, evaluator: object, metrics: Mapping[str, float], failed: str = ""
) -> EvaluatorSummary:
    """The :class:`EvaluatorSummary` of one evaluator's returned ``metrics``."""
    return EvaluatorSummary(
        key, caption_of(evaluator), _headline(evaluator, metrics), metrics, failed
    )


def caption_of(evaluator: object) -> str:
    """Its ``caption``, else the first sentence of its class docstring."""
    caption = getattr(evaluator, "caption", None)
    if caption:
        return " ".join(str(caption).split())
    doc = (type(evaluator).__doc__ or "").strip()
    first = " ".join(doc.split("\n\n")[0].split())
    return first.split(". ")[0].rstrip(".") + "." if first else type(evaluator).__name__


def _headline(
    evaluator: object, metrics: Mapping[str, float]
) -> tuple[tuple[str, float, str], ...]:
    spec = getattr(evaluator, "headline", None) or {}
    chosen: list[tuple[str, float, str]] = []
    for pattern, meaning in spec.items():
        for name in metrics:
            if fnmatch.fnmatchcase(name, pattern) and name not in {c[0] for c in chosen}:
                chosen.append((name, metrics[name], str(meaning)))
    if not spec:
        chosen = [(name, metrics[name], "") for name in list(metrics)[:DEFAULT_HEADLINES]]
    return tuple(chosen[:MAX_HEADLINES])


def headline_metrics(summaries: Sequence[EvaluatorSummary]) -> dict[str, float]:
    """``eval/<key>/<name>`` of every headline number (finite ones only)."""
    return {
        f"eval/{s.key}/{name}": value
        for s in summaries
        for name, value, _ in s.headline
        if math.isfinite(value)
    }


def format_value(value: float) -> str:
    """A number as a reader wants it: integers plain, others to 4 significant digits."""
    if not math.isfinite(value):
        return str(value)
    if float(value).is_integer() and abs(value) < 1e9:
        return str(int(value))
    return f"{value:.4g}"


def console_summary(
    summaries: Sequence[EvaluatorSummary],
    where: str,
    tensorboard: str,
    note: str | None,
    claims: Sequence[tuple[str, Outcome]] = (),
) -> str:
    """The block a run prints at its end: per evaluator its caption and headline numbers,
    then a line per declared claim the run decides on its own, with its verdict."""
    lines = ["", "What the run found:"]
    for s in summaries:
        lines.append(f"  {s.key}: {s.caption}")
        if s.failed:
            lines.append(f"      FAILED: {s.failed}")
        width = max((len(name) for name, _, _ in s.headline), default=0)
        for name, value, meaning in s.headline:
            text = f"      {name.ljust(width)}  {format_value(value):>10}"
            lines.append(f"{text}  {meaning}".rstrip())
    if note:
        lines.append(f"  Note: {' '.join(str(note).split())}")
    if claims:
        lines.append("Claims this run decides (`robossl claims` for all):")
        width = max(len(name) for name, _ in claims)
        for name, outcome in claims:
            lines.append(f"  {name.ljust(width)}  {outcome.verdict}: {outcome.ours}".rstrip())
    lines.append(f"Results in {where} (results.md, metrics.json, one folder per evaluator)")
    lines.append(f"TensorBoard: tensorboard --logdir {tensorboard}")
    return "\n".join(lines)
