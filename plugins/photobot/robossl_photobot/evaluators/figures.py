"""The evaluators' figures: one adjustment as in Figs 6.5/6.7, and error curves as in 6.8/6.9."""

from __future__ import annotations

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
    import matplotlib.pyplot as plt
    from matplotlib.patches import ConnectionPatch

    first = adjustment.steps[0]
    final = adjustment.steps[adjustment.best]
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.2))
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
    fig.suptitle(title, fontsize=10)
    return fig


def curves_figure(curves: Mapping[str, np.ndarray], title: str, scenes=None):
    """Mean +- std keypoint error per step, one line per setting (``(runs, steps + 1)``).

    With ``scenes`` (the preset of each run) one panel per scene, as Figs 6.8 and 6.9 plot
    them, the band one standard deviation over that scene's runs (its repeats).
    """
    import matplotlib.pyplot as plt

    groups = [(None, slice(None))]
    if scenes is not None:
        groups = [(s, np.asarray(scenes) == s) for s in dict.fromkeys(scenes)]
    cols = min(3, len(groups))
    rows = -(-len(groups) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, (scene, chosen) in zip(axes.flat, groups, strict=False):
        for label, errors in curves.items():
            part = errors[chosen]
            mean, std = np.nanmean(part, axis=0), np.nanstd(part, axis=0)
            steps = np.arange(len(mean))
            ax.plot(steps, mean, marker="o", ms=3, label=label)
            ax.fill_between(steps, mean - std, mean + std, alpha=0.15)
        ax.set_xlabel("adjustment step")
        ax.set_ylabel("mean keypoint error (px)")
        ax.set_yscale("log")
        if scene is not None:
            ax.set_title(scene.replace("_", " "), fontsize=9)
    for ax in list(axes.flat)[len(groups) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
