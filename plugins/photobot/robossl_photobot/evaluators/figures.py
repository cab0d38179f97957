"""The evaluators' figures: one adjustment as in Figs 6.5/6.7, and error curves as in 6.8/6.9."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping

import numpy as np

from robossl_photobot.adjust import Adjustment

__all__ = ["adjustment_figure", "curves_figure"]


def adjustment_figure(adjustment: Adjustment, title: str):
    """Padded reference | initial view | final photo (cropped to the reference's box).

    The initial step's correspondences are drawn from the reference to the initial view,
    green where the estimator kept them, red where it rejected them, so what PnP had to
    work with is visible beside where it took the camera.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import ConnectionPatch

    first = adjustment.steps[0]
    final = adjustment.steps[adjustment.best]
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    axes = fig.subplots(1, 3)
    panels = [
        (adjustment.reference.image, "reference (padded)"),
        (first.view.rgb, f"initial view, {first.error_px:.1f} px"),
        (adjustment.photo, f"final photo (step {adjustment.best}), {final.error_px:.1f} px"),
    ]
    for ax, (image, label) in zip(axes, panels, strict=True):
        ax.imshow(image)
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    inliers = first.solution.inliers
    for i, (a, b) in enumerate(zip(first.matches.points_a, first.matches.points_b, strict=True)):
        colour = "lime" if i < len(inliers) and inliers[i] else "red"
        axes[0].plot(*a, "o", ms=2.5, color=colour)
        axes[1].plot(*b, "o", ms=2.5, color=colour)
        line = ConnectionPatch(
            xyA=a, xyB=b, coordsA="data", coordsB="data", axesA=axes[0], axesB=axes[1]
        )
        line.set(color=colour, lw=0.6)
        fig.add_artist(line)
    marks = [
        Line2D([], [], color="lime", marker="o", ms=4, lw=0.8, label="kept by the estimator"),
        Line2D([], [], color="red", marker="o", ms=4, lw=0.8, label="rejected (outlier)"),
    ]
    fig.legend(handles=marks, loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    return fig


def curves_figure(curves: Mapping[str, np.ndarray], title: str, scenes=None):
    """Mean keypoint error per step, one line per setting (``(runs, steps + 1)``), the shaded
    band +- one std over runs; settings whose curves coincide are drawn dashed on top and
    named as equal in the legend.

    With ``scenes`` (the preset of each run) one panel per scene, as Figs 6.8 and 6.9 plot
    them, the band one standard deviation over that scene's runs (its repeats).
    """
    from matplotlib.patches import Patch

    from robossl import figures

    groups = [(None, slice(None))]
    if scenes is not None:
        groups = [(s, np.asarray(scenes) == s) for s in dict.fromkeys(scenes)]
    cols = min(3, len(groups))
    rows = -(-len(groups) // cols)
    fig, axes = figures.new_figure(rows, cols, panel=(4.2, 3.2))
    colours = figures.colors(len(curves))
    for ax, (scene, chosen) in zip(axes.flat, groups, strict=False):
        for (label, errors), colour in zip(curves.items(), colours, strict=True):
            part = errors[chosen]
            mean, std = np.nanmean(part, axis=0), np.nanstd(part, axis=0)
            steps = np.arange(len(mean))
            ax.plot(steps, mean, marker="o", ms=3, label=label, color=colour)
            ax.fill_between(steps, mean - std, mean + std, alpha=0.15, color=colour)
        ax.set_xlabel("adjustment step")
        ax.set_ylabel("mean keypoint error [px]")
        ax.set_yscale("log")
        figures.integer_axis(ax, "x")
        figures.mark_identical(ax)
        if scene is not None:
            figures.fit_title(ax, scene.replace("_", " "))
    for ax in list(axes.flat)[len(groups) :]:
        ax.axis("off")
    first = axes.flat[0]
    handles, labels = first.get_legend_handles_labels()
    handles.append(Patch(color="0.6", alpha=0.4, label="+- 1 std over runs"))
    fig.legend(handles=handles, loc="outside right upper", fontsize=7.5, frameon=False)
    # the suptitle wrapped to the panels' width (9 pt: about 0.6 x 9 pt a character)
    chars = max(30, int(0.8 * fig.get_figwidth() * 72 / (0.6 * 9)))
    fig.suptitle("\n".join(textwrap.wrap(title, chars)), fontsize=9)
    return fig
