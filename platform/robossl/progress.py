"""An evaluator's progress, drawn like training's: Lightning's Rich bar, one per evaluator.

Evaluation can run for minutes (placing episodes, RANSAC pairs, IK goals); without a bar
the console is silent after training's last epoch. An evaluator wraps its main loop::

    for episode in track(ctx, range(self.num_rollouts), "episodes"):
        ...

or, where the loop is not one iterable, advances a bar itself::

    with progress(ctx, total=len(pairs), unit="pairs") as advance:
        ...; advance()

The bar has the columns of Lightning's ``RichProgressBar`` (description, bar, done/total,
elapsed • remaining, speed per second), its theme, and says which evaluator it
is (``eval/pvp.placing``). It draws on the terminal only; without one (a log file, a pipe) the
finished bar is one line, so logs stay short.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator, Sized
from typing import Any, TypeVar

__all__ = ["progress", "track"]

T = TypeVar("T")


@contextlib.contextmanager
def progress(ctx: Any, total: int | None, unit: str) -> Iterator[Callable[[int], None]]:
    """A bar for ``ctx``'s evaluator; yields ``advance(n=1)``.

    Args:
        ctx: the evaluator's :class:`~robossl.context.EvalContext` (its ``key`` names the bar).
        total: how many ``unit`` the evaluator will do (None: unknown, the bar pulses).
        unit: what one step is, plural (``episodes``, ``pairs``, ``goals``).
    """
    from rich.progress import Progress

    columns = _columns(unit)
    with Progress(*columns, transient=False, auto_refresh=True) as bar:
        # Lightning's columns spell an unknown total as infinity (a pulsing bar, "--")
        size = float("inf") if total is None else total
        task = bar.add_task(f"eval/{getattr(ctx, 'key', '') or 'evaluator'}", total=size)

        def advance(n: int = 1) -> None:
            bar.advance(task, n)

        yield advance


def track(ctx: Any, items: Iterable[T], unit: str, total: int | None = None) -> Iterator[T]:
    """Iterate ``items`` under a :func:`progress` bar (``total`` defaults to ``len(items)``)."""
    if total is None and isinstance(items, Sized):
        total = len(items)
    with progress(ctx, total, unit) as advance:
        for item in items:
            yield item
            advance(1)


def _columns(unit: str) -> list[Any]:
    """Lightning's bar columns and theme, with the count's ``unit`` after it."""
    import math
    from datetime import timedelta

    from lightning.pytorch.callbacks.progress.rich_progress import (
        BatchesProcessedColumn,
        CustomBarColumn,
        RichProgressBarTheme,
    )
    from rich.progress import ProgressColumn, TextColumn
    from rich.text import Text

    theme = RichProgressBarTheme()

    class TimeColumn(ProgressColumn):
        """Elapsed • remaining as Lightning's bar shows them; no estimate without a total."""

        max_refresh = 0.5

        def render(self, task: Any) -> Text:
            elapsed = task.finished_time if task.finished else task.elapsed
            known = task.total is not None and math.isfinite(task.total)
            remaining = task.time_remaining if known else None
            spell = [
                "-:--:--" if t is None else str(timedelta(seconds=int(t)))
                for t in (elapsed, remaining)
            ]
            return Text(" • ".join(spell), style=theme.time)

    class SpeedColumn(ProgressColumn):
        def render(self, task: Any) -> Text:
            speed = f"{task.speed:.2f}" if task.speed is not None else "0.00"
            return Text(f"{speed}/s", style=theme.processing_speed)

    return [
        TextColumn("[progress.description]{task.description}"),
        CustomBarColumn(
            complete_style=theme.progress_bar,
            finished_style=theme.progress_bar_finished,
            pulse_style=theme.progress_bar_pulse,
        ),
        BatchesProcessedColumn(style=theme.batch_progress),
        TextColumn(unit),
        TimeColumn(),
        SpeedColumn(),
    ]
