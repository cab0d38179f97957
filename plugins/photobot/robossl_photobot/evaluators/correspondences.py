"""``photobot.correspondences``: share of correct matches by backend, same- vs cross-scene.

Section 6.3.3's claim is that local features (SIFT) fail across scenes while DINO features
do not. Each backend matches the padded reference to the initial view of every pair; a
match is correct within ``tolerance_px`` of the reference point's true place, the same part
of the same kind of object or person (:func:`~robossl_photobot.evaluators.pairs.true_matches`;
matches on the room or the table, or whose truth is unknown, are left out and counted). The
oracle row (the semantic oracle without noise or outliers) is the ceiling of the scoring.
Beside the mean of the pairs' shares, the table gives the share pooled over all scored
matches and its binomial standard error, ``sqrt(p (1 - p) / n)``: with a few dozen scored
matches two backends are only told apart when they differ by more than that.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Annotated

import numpy as np
from annotated_types import Gt

from robossl.evaluation import EvalContext, Needs, rng, save_figure, track, write_table
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.evaluators.pairs import (
    MatcherName,
    PairStudy,
    feature_matcher,
    oracle_matcher,
    true_matches,
)
from robossl_photobot.matchers import correct_share
from robossl_photobot.pnp import pad_reference

__all__ = ["CorrespondenceQuality"]


class CorrespondenceQuality:
    """Share of matches within ``tolerance_px`` per backend, on same- and cross-scene pairs.

    Args:
        matchers: backends to score (``oracle``, ``sift``, ``dino``, ``dense``,
            ``dense_privileged``).
        k: matches asked of each backend per pair.
        tolerance_px: a match is correct this close to the truth (the dissertation: 10 px).
        num_pairs: pairs of each kind (same-scene, cross-scene).
        dino_weights: as ``photobot.ransac``'s ``study.dino_weights``.
        study: the pairs' cameras and scenes (as ``photobot.ransac``; its ``num_pairs``,
            ``matcher``, ``dino_weights`` and ``cross_scene`` are set here).
        dense_weights: as ``photobot.ransac``'s ``study.dense_weights``.
    """

    needs = Needs(simulator=True)
    caption = (
        "Share of each matcher's correspondences within tolerance of the truth, on same- and "
        "cross-scene pairs (the oracle row is the semantic oracle without noise or outliers, a "
        "stand-in: the ceiling of the scoring)."
    )
    headline = {"*/*": "correct share of the correspondences, fraction"}

    def __init__(
        self,
        matchers: list[MatcherName] = ["oracle", "sift", "dino"],  # noqa: B006
        k: Annotated[int, Gt(3)] = 30,
        tolerance_px: PositiveFloat = 10.0,
        num_pairs: PositiveInt = 4,
        dino_weights: str = "random",
        study: PairStudy = PairStudy(),  # noqa: B008 (frozen)
        dense_weights: str = "shipped",
    ):
        self.dense_weights = dense_weights
        self.matchers, self.k, self.tolerance_px = list(matchers), k, tolerance_px
        self.num_pairs, self.dino_weights = num_pairs, dino_weights
        self.study = study
        self.image_size = study.image_size

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        seed = int(rng(ctx, "pairs").integers(2**31))
        rows, metrics = [], {}
        for kind in ("same", "cross"):
            study = dataclasses.replace(
                self.study, num_pairs=self.num_pairs, cross_scene=kind == "cross"
            )
            pairs = study.make(ctx.simulator, seed)
            for name in self.matchers:
                shares, scored, correct, seconds = [], 0, 0, []
                matcher = feature_matcher(
                    name, self.dino_weights, self.image_size, seed, self.dense_weights
                )
                for pair in track(ctx, pairs, f"pairs ({kind}, {name})"):
                    pair.restart()
                    view = pair.task.view(pair.physics)
                    padded = pad_reference(pair.reference.rgb, *view.rgb.shape[:2])
                    backend = matcher or oracle_matcher(pair, padded, 0.0, seed)
                    start = time.perf_counter()
                    matches = backend.match(padded.image, view.rgb, self.k)
                    seconds.append(time.perf_counter() - start)
                    if not len(matches):
                        continue
                    truth = true_matches(pair, padded, matches.points_a)
                    share, count = correct_share(matches, truth, self.tolerance_px)
                    if count:
                        shares.append(share)
                        scored += count
                        correct += round(share * count)
                share = float(np.mean(shares)) if shares else float("nan")
                pooled = correct / scored if scored else float("nan")
                rows.append(
                    {
                        "pairs": f"{kind}-scene",
                        "matcher": name,
                        f"correct_within_{self.tolerance_px:g}px": share,
                        "matches_scored": scored,
                        "pooled": pooled,
                        "binomial_se": float(np.sqrt(pooled * (1 - pooled) / scored))
                        if scored
                        else float("nan"),
                        "ms_per_pair": 1e3 * float(np.mean(seconds)),
                    }
                )
                metrics[f"{kind}/{name}"] = share
        write_table(
            rows,
            ctx.output_dir,
            "correspondences",
            title=(
                f"Share of correct correspondences (within {self.tolerance_px:g} px), k = "
                f"{self.k}, {self.num_pairs} pairs of each kind, robot {self.image_size} x "
                f"{self.study.width} px, DINO weights: {self.dino_weights}"
            ),
        )
        save_figure(ctx, share_figure(rows, self.tolerance_px), "correspondences")
        return metrics


def share_figure(rows: list[dict], tolerance_px: float):
    """Correct share per matcher, same- and cross-scene pairs side by side, with the
    binomial standard error of the pooled share."""
    from robossl import figures

    fig, axes = figures.new_figure(1, 1, panel=(4.8, 3.2))
    ax = axes[0, 0]
    matchers = list(dict.fromkeys(r["matcher"] for r in rows))
    kinds = list(dict.fromkeys(r["pairs"] for r in rows))
    width = 0.8 / len(kinds)
    for i, (kind, colour) in enumerate(zip(kinds, figures.colors(len(kinds)), strict=True)):
        mine = {r["matcher"]: r for r in rows if r["pairs"] == kind}
        x = np.arange(len(matchers)) + i * width
        shares = [mine[m]["pooled"] if m in mine else np.nan for m in matchers]
        errors = [mine[m]["binomial_se"] if m in mine else np.nan for m in matchers]
        ax.bar(x, shares, width, yerr=errors, capsize=3, color=colour, label=kind)
    ax.set_xticks(np.arange(len(matchers)) + 0.4 - width / 2, matchers)
    ax.set(xlabel="matcher", ylabel=f"correct share (within {tolerance_px:g} px)", ylim=(0, 1.05))
    figures.legend(ax, title="pairs")
    return fig
