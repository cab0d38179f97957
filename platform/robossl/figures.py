"""The house style of every chapter's figures, and the checks a figure must pass to be read.

A reader of a run's PNGs (and of TensorBoard's images tab) has no code beside them, so
each figure carries what it needs: axis labels with units, a legend when colours or
styles mean something, integer ticks for counts and steps, titles that fit, colours that
do not repeat, curves that lie on top of each other said to do so. The helpers here make
that the easy path:

- :func:`new_figure`: a constrained-layout figure of equal panels, sized per panel.
- :func:`colors`: as many distinct colours as lines (tab10, then tab20, then a hue wheel).
- :func:`integer_axis`: integer ticks on an axis of counts or steps.
- :func:`legend`: a legend when an axes has more than one labelled artist, outside the
  panel when there are many; :func:`figure_legend`: one for panels that share their curves.
- :func:`mark_identical`: curves with the same data drawn dashed on top, labelled as equal.
- :func:`fit_title`: a title wrapped to its panel's width.

:func:`check_figure` lists what a figure still lacks; :func:`recording` collects those
lists for every figure an evaluator saves (:func:`robossl.evaluation.save_figure`), which
is how the chapters' figure tests read the real matplotlib objects of a real run.
"""

from __future__ import annotations

import contextlib
import re
import textwrap
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "FigureRecord",
    "check_figure",
    "colors",
    "figure_legend",
    "fit_title",
    "integer_axis",
    "legend",
    "mark_identical",
    "new_figure",
    "recording",
]

#: one panel's size in inches: readable at TensorBoard's default image width
PANEL = (4.2, 3.0)
#: font sizes of the house style
FONT = {"font.size": 8.5, "axes.titlesize": 9, "axes.labelsize": 8.5, "legend.fontsize": 7.5}
#: legends with more entries than this go outside the panel, right of it
LEGEND_INSIDE_MAX = 5

#: words in an axis label that say its data are counts or steps (integer ticks expected)
COUNT_WORDS = re.compile(
    r"\b(steps?|counts?|number|episodes?|epochs?|iterations?|demos?|demonstrations)\b|#",
    re.IGNORECASE,
)
#: words in an axis label that name a quantity with a unit (a unit in [..] or (..) expected)
UNIT_WORDS = re.compile(
    r"\b(error|time|distance|angle|position|velocity|length|duration|torque|force|"
    r"width|height|latency|speed|depth)\b",
    re.IGNORECASE,
)
_UNIT = re.compile(r"\[[^\]]+\]|\([^)]*[a-zA-Z%°][^)]*\)")


def new_figure(
    rows: int = 1,
    cols: int = 1,
    *,
    panel: tuple[float, float] = PANEL,
    sharex: bool | str = False,
    sharey: bool | str = False,
) -> tuple[Figure, Any]:
    """A figure of ``rows x cols`` equal panels, laid out so nothing leaves the canvas.

    Returns ``(figure, axes)`` with ``axes`` a 2-D array (``axes[r, c]``).
    """
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    with rc_context(FONT):
        fig = Figure(figsize=(panel[0] * cols, panel[1] * rows), layout="constrained")
        axes = fig.subplots(rows, cols, squeeze=False, sharex=sharex, sharey=sharey)
    for ax in axes.flat:
        for item in (ax.xaxis.label, ax.yaxis.label, ax.title):
            item.set_fontsize(FONT["axes.labelsize"])
        ax.tick_params(labelsize=FONT["font.size"] - 1)
    return fig, axes


def colors(n: int) -> list[Any]:
    """``n`` distinct colours: tab10 up to 10, tab20 up to 20, evenly spaced hues beyond."""
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [colormaps["tab20"](i) for i in range(n)]
    return [colormaps["hsv"](i / n) for i in range(n)]


def integer_axis(ax: Axes, which: Literal["x", "y", "both"] = "x") -> None:
    """Integer ticks on the ``which`` axis of ``ax`` (counts, steps, epochs)."""
    from matplotlib.ticker import MaxNLocator

    for name in ("x", "y") if which == "both" else (which,):
        getattr(ax, f"{name}axis").set_major_locator(MaxNLocator(integer=True))


def legend(ax: Axes, *, title: str | None = None, **kwargs: Any) -> Any:
    """The axes' legend when it has more than one labelled artist (None otherwise).

    Up to :data:`LEGEND_INSIDE_MAX` entries sit inside at the best place; more go outside,
    right of the panel, where they hide no data.
    """
    handles, labels = ax.get_legend_handles_labels()
    if len(labels) < 2:
        return None
    if len(labels) > LEGEND_INSIDE_MAX:
        kwargs.setdefault("loc", "upper left")
        kwargs.setdefault("bbox_to_anchor", (1.01, 1.0))
        kwargs.setdefault("borderaxespad", 0.0)
    kwargs.setdefault("fontsize", FONT["legend.fontsize"])
    kwargs.setdefault("frameon", False)
    return ax.legend(handles, labels, title=title, **kwargs)


def mark_identical(ax: Axes, atol: float = 1e-9) -> list[tuple[str, str]]:
    """Draw each curve whose data equal an earlier one's dashed, and say so in its label.

    Returns ``(label, label of the curve it equals)`` pairs, for a note under the figure.
    """
    import numpy as np

    lines = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
    same: list[tuple[str, str]] = []
    dashes = ["--", ":", "-."]
    markers = ["o", "s", "^", "v", "D", "x", "P", "*"]
    for i, line in enumerate(lines):
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        for earlier in lines[:i]:
            ex, ey = (np.asarray(v, dtype=float) for v in earlier.get_data())
            if (
                x.shape == ex.shape
                and np.allclose(x, ex, atol=atol, equal_nan=True)
                and (np.allclose(y, ey, atol=atol, equal_nan=True))
            ):
                label = line.get_label()
                line.set_linestyle(dashes[len(same) % len(dashes)])
                line.set_marker(markers[len(same) % len(markers)])  # many equal curves differ too
                line.set_markersize(3.5)
                line.set_linewidth(max(line.get_linewidth(), 1.0) + 0.6)
                line.set_label(f"{label} (= {earlier.get_label()})")
                line.set_zorder(earlier.get_zorder() + 1)
                same.append((label, earlier.get_label()))
                break
    return same


def fit_title(ax: Axes, text: str, **kwargs: Any) -> Any:
    """A title wrapped to the panel's width (about 2 characters per mm at the house font)."""
    # the panel's share of the figure before layout; labels and margins take some of it
    width_in = 0.85 * ax.get_position().width * ax.figure.get_figwidth()
    chars = max(20, int(width_in * 72 / (0.6 * FONT["axes.titlesize"])))
    return ax.set_title("\n".join(textwrap.wrap(text, chars)), **kwargs)


# -- checks ---------------------------------------------------------------------------------


def check_figure(fig: Figure) -> list[str]:
    """What ``fig`` lacks of the house style, one sentence each (empty: it passes).

    Each axes with visible axis lines needs an x and a y label (or a labelled axes it
    shares that axis with), a unit in brackets where the label names a physical quantity,
    a legend when it has more than one labelled artist, integer ticks where the label says
    counts or steps, labelled curves that differ in colour, style or marker, and no curve
    hidden exactly under another unless it is marked as equal (:func:`mark_identical`). A
    colourbar needs a label. Nothing (text, legends) may be drawn outside the figure.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if hasattr(fig.canvas, "get_renderer") else FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    problems: list[str] = []
    for index, ax in enumerate(fig.axes):
        name = _axes_name(ax, index)
        if getattr(ax, "_colorbar", None) is not None:
            label = ax.get_ylabel() or ax.get_xlabel()
            if not label.strip():
                problems.append(f"{name}: a colourbar without a label")
            continue
        if not ax.axison or not ax.get_visible() or _is_image_panel(ax):
            continue
        problems += _check_labels(ax, name)
        problems += _check_legend(ax, fig, name)
        problems += _check_integer_ticks(ax, name)
        problems += _check_styles(ax, name)
    problems += _check_inside(fig, renderer)
    return problems


def _is_image_panel(ax: Axes) -> bool:
    """An axes without ticks showing an image or nothing: a frame (or a blank cell) of a
    strip, labelled by its row and column titles."""
    no_ticks = not len(ax.get_xticks()) and not len(ax.get_yticks())
    return no_ticks and not ax.lines and not ax.collections


def figure_legend(fig: Figure, ax: Axes, **kwargs: Any) -> Any:
    """One legend for the whole figure, from ``ax``'s labelled artists, right of the panels
    (the panels of a row share their curves; one legend names them for all)."""
    handles, labels = ax.get_legend_handles_labels()
    kwargs.setdefault("fontsize", FONT["legend.fontsize"])
    kwargs.setdefault("frameon", False)
    return fig.legend(handles, labels, loc="outside right upper", **kwargs)


def _axes_name(ax: Axes, index: int) -> str:
    title = ax.get_title().split("\n")[0] or ax.get_title("left") or f"axes {index}"
    return f"axes {index} ({title[:40]})" if title != f"axes {index}" else title


def _check_labels(ax: Axes, name: str) -> list[str]:
    problems = []
    for axis in ("x", "y"):
        label = _label_of(ax, axis)
        if not label.strip():
            problems.append(f"{name}: no {axis} label")
        elif UNIT_WORDS.search(label) and not _UNIT.search(label):
            problems.append(f"{name}: {axis} label {label!r} names a quantity but no unit")
    return problems


def _label_of(ax: Axes, axis: str) -> str:
    """The axis label of ``ax``, or of an axes sharing that axis (outer labels of a grid)."""
    own = ax.get_xlabel() if axis == "x" else ax.get_ylabel()
    if own.strip():
        return own
    shared = ax.get_shared_x_axes() if axis == "x" else ax.get_shared_y_axes()
    bare = not len(ax.get_xticks() if axis == "x" else ax.get_yticks())
    grid = _same_column_or_row(ax, axis) if bare else []
    for other in [*shared.get_siblings(ax), *grid]:
        text = other.get_xlabel() if axis == "x" else other.get_ylabel()
        if text.strip():
            return text
    if axis == "x" and _only_categorical(ax):
        return "categories"  # named categories along x label themselves
    return ""


def _same_column_or_row(ax: Axes, axis: str) -> list[Axes]:
    """The other axes of ``ax``'s grid column (for x) or row (for y): a grid of panels
    without ticks that share what an axis shows is labelled once, on its outer edge."""
    spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
    if spec is None:
        return []
    span = spec.colspan if axis == "x" else spec.rowspan
    out = []
    for other in ax.figure.axes:
        theirs = other.get_subplotspec() if hasattr(other, "get_subplotspec") else None
        if other is ax or theirs is None or theirs.get_gridspec() is not spec.get_gridspec():
            continue
        if (theirs.colspan if axis == "x" else theirs.rowspan) == span:
            out.append(other)
    return out


def _only_categorical(ax: Axes) -> bool:
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    return bool(labels) and not all(_is_number(t) for t in labels)


def _is_number(text: str) -> bool:
    try:
        float(text.replace("\u2212", "-"))
    except ValueError:
        return False
    return True


def _check_legend(ax: Axes, fig: Figure, name: str) -> list[str]:
    _, labels = ax.get_legend_handles_labels()
    if len(labels) > 1 and ax.get_legend() is None and not fig.legends:
        return [f"{name}: {len(labels)} labelled artists but no legend"]
    return []


def _check_integer_ticks(ax: Axes, name: str) -> list[str]:
    problems = []
    for axis_name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
        label = _label_of(ax, axis_name)
        if not COUNT_WORDS.search(label) or axis.get_scale() != "linear":
            continue
        if not _numeric_ticks(ax, axis_name):
            continue
        low, high = sorted(axis.get_view_interval())
        ticks = [t for t in axis.get_majorticklocs() if low - 1e-9 <= t <= high + 1e-9]
        if any(abs(t - round(t)) > 1e-6 for t in ticks):
            shown = ", ".join(f"{t:g}" for t in ticks[:6])
            problems.append(f"{name}: {axis_name} ticks of {label!r} are not integers ({shown})")
    return problems


def _numeric_ticks(ax: Axes, axis: str) -> bool:
    labels = ax.get_xticklabels() if axis == "x" else ax.get_yticklabels()
    texts = [t.get_text() for t in labels if t.get_text()]
    return not texts or all(_is_number(t) for t in texts)


def _check_styles(ax: Axes, name: str) -> list[str]:
    import numpy as np
    from matplotlib.colors import to_rgba

    lines = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
    problems, seen = [], {}
    for line in lines:
        style = (to_rgba(line.get_color()), line.get_linestyle(), str(line.get_marker()))
        if style in seen:
            problems.append(
                f"{name}: curves {seen[style]!r} and {line.get_label()!r} share colour and style"
            )
        seen.setdefault(style, line.get_label())
    for i, line in enumerate(lines):
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        for earlier in lines[:i]:
            ex, ey = (np.asarray(v, dtype=float) for v in earlier.get_data())
            same = x.shape == ex.shape and np.allclose(x, ex, equal_nan=True)
            differs = (line.get_linestyle(), str(line.get_marker())) != (
                earlier.get_linestyle(),
                str(earlier.get_marker()),
            )
            marked = "(= " in line.get_label() and differs
            if same and np.allclose(y, ey, equal_nan=True) and not marked:
                problems.append(
                    f"{name}: curve {line.get_label()!r} lies exactly on {earlier.get_label()!r} "
                    f"(hidden; use figures.mark_identical)"
                )
                break
    return problems


def _check_inside(fig: Figure, renderer: Any) -> list[str]:
    from matplotlib.text import Text

    box = fig.bbox
    problems = []
    # 3-D axes place the labels of ticks they do not draw anywhere: only 2-D ticks count
    axes = [(ax, axis) for ax in fig.axes for axis in _axes_of(ax)]
    ticks = {id(t) for _, axis in axes for t in _tick_texts(axis)}
    drawn = {
        id(t)
        for ax, axis in axes
        if ax.axison and ax.get_visible() and not hasattr(ax, "zaxis")
        for t in _drawn_ticks(axis)
    }
    artists = [
        t
        for t in fig.findobj(Text)
        if t.get_visible() and t.get_text().strip() and (id(t) not in ticks or id(t) in drawn)
    ]
    artists += [lg for ax in fig.axes if (lg := ax.get_legend()) is not None] + list(fig.legends)
    for artist in artists:
        if isinstance(artist, Text) and not _in_visible_axes(artist):
            continue
        extent = artist.get_window_extent(renderer)
        if (
            extent.x0 < box.x0 - 1
            or extent.y0 < box.y0 - 1
            or extent.x1 > box.x1 + 1
            or extent.y1 > box.y1 + 1
        ):
            what = artist.get_text()[:40] if isinstance(artist, Text) else "a legend"
            problems.append(f"{what!r} is drawn outside the figure")
    return problems


def _axes_of(ax: Axes) -> list[Any]:
    return [ax.xaxis, ax.yaxis, *([ax.zaxis] if hasattr(ax, "zaxis") else [])]


def _tick_texts(axis: Any) -> list[Any]:
    return [
        t
        for tick in axis.get_major_ticks() + axis.get_minor_ticks()
        for t in (tick.label1, tick.label2)
    ]


def _drawn_ticks(axis: Any) -> list[Any]:
    """The tick labels matplotlib draws: those of ticks inside the view interval."""
    low, high = sorted(axis.get_view_interval())
    span = (high - low) * 1e-9
    return [
        t
        for tick in axis.get_major_ticks() + axis.get_minor_ticks()
        if low - span <= tick.get_loc() <= high + span
        for t in (tick.label1, tick.label2)
        if t.get_visible()
    ]


def _in_visible_axes(text: Any) -> bool:
    ax = text.axes
    return ax is None or (ax.get_visible() and (ax.axison or text in ax.texts or text is ax.title))


# -- recording, for the figure tests --------------------------------------------------------


@dataclass
class FigureRecord:
    """One saved figure: which evaluator saved it, its name, and what it lacks."""

    evaluator: str
    name: str
    problems: list[str] = field(default_factory=list)


_RECORDS: list[list[FigureRecord]] = []


@contextlib.contextmanager
def recording() -> Iterator[list[FigureRecord]]:
    """Collect a :class:`FigureRecord` for every figure saved inside the block."""
    records: list[FigureRecord] = []
    _RECORDS.append(records)
    try:
        yield records
    finally:
        _RECORDS.remove(records)


def record(evaluator: str, name: str, fig: Figure) -> None:
    """Called by ``save_figure``: check ``fig`` when a :func:`recording` block is open."""
    if _RECORDS:
        problems = check_figure(fig)
        for records in _RECORDS:
            records.append(FigureRecord(evaluator, name, list(problems)))


def summarise_problems(records: Sequence[FigureRecord]) -> str:
    """The records' problems as lines ``<evaluator>/<figure>: <problem>``."""
    return "\n".join(f"{r.evaluator}/{r.name}: {p}" for r in records for p in r.problems)
