"""``photobot.view_match``: how close the final photo comes to the reference, against the
"reference suggestion only" baseline (the initial view), our stand-in for Fig 6.6b's study.

The dissertation asked people which photo matched the reference better. With ground truth we
measure it, for every matcher on the same pairs (object and person presets): the camera pose
error to the reference's camera (metres, degrees; the reference camera has other intrinsics,
so even a perfect layout match leaves some), the layout agreement (the mean IoU, over the
subject classes both scenes hold, of their masks in the reference and in the photo cropped to
the reference's box) and the keypoint error. Each matcher's final photos are compared with
the initial views by paired tests over the pairs (:mod:`~robossl_photobot.evaluators.paired`).
The adjustment runs as the robot would, stopping after ``patience`` steps without a smaller
keypoint distance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Annotated, Literal

import cv2
import numpy as np
from annotated_types import Gt

from robossl.evaluation import (
    EvalContext,
    Needs,
    progress,
    rng,
    save_figure,
    track,
    write_table,
)
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.camera import pose_error
from robossl_photobot.evaluators.figures import adjustment_figure
from robossl_photobot.evaluators.paired import paired_test
from robossl_photobot.evaluators.pairs import (
    MatcherName,
    Pair,
    PairStudy,
    run_adjustment,
    scale_threshold,
)
from robossl_photobot.studio import View
from robossl_photobot.styles import STYLES, Style, stylise

__all__ = ["ReferenceStyles", "ViewMatch", "layout_iou", "view_match_rows"]

#: segments that are not layout: the room, the arm (never in the reference's scene), and
#: the table and stool, whose size and place vary between seeds
_NOT_LAYOUT = ("background", "robot", "table", "chair")

#: the view_match columns that are scores (smaller is better except the IoU)
SCORES = ("pose_error_m", "pose_error_deg", "layout_iou", "keypoint_error_px")


def layout_iou(reference: View, view: View, box: tuple[int, int, int, int], classes=None) -> float:
    """Mean IoU of class masks: the reference's classes (those in ``classes`` when given)
    against ``view`` cropped to ``box`` (the reference's place in the padded image) and
    scaled to the reference's size."""
    x0, y0, x1, y1 = box
    h, w = reference.segmentation.shape
    crop = view.segmentation[y0:y1, x0:x1].astype(np.int32)
    crop = cv2.resize(crop, (w, h), interpolation=cv2.INTER_NEAREST)
    scores = []
    names = set(reference.names.values()) - set(_NOT_LAYOUT)
    for name in sorted(names if classes is None else names & set(classes)):
        ref_mask = np.isin(
            reference.segmentation, [i for i, n in reference.names.items() if n == name]
        )
        mask = np.isin(crop, [i for i, n in view.names.items() if n == name])
        union = (ref_mask | mask).sum()
        if ref_mask.any():
            scores.append((ref_mask & mask).sum() / union)
    return float(np.mean(scores)) if scores else float("nan")


def view_match_rows(
    pairs: Sequence[Pair], matcher, label: str, study: PairStudy, settings: dict, seed: int
) -> tuple[list[dict], object]:
    """The initial view and the final photo of every pair with one matcher, scored.

    ``matcher`` None is each pair's semantic oracle; ``settings`` holds ``estimator``,
    ``k``, ``steps`` and ``patience``. Returns two rows per pair (``photo`` ``initial`` /
    ``final``), with the pair's scene, the matcher's ``label`` and what the first step did
    (``first_step``: the move, or why the camera stayed), and the last pair's
    :class:`~robossl_photobot.adjust.Adjustment` (for the example figure).
    """
    rows, adjustment = [], None
    for pair in pairs:
        adjustment = run_adjustment(
            pair,
            matcher,
            settings["estimator"],
            k=settings["k"],
            steps=settings["steps"],
            outlier_rate=study.outlier_rate,
            noise_px=study.oracle_noise_px,
            seed=seed,
            patience=settings["patience"],
        )
        box = adjustment.reference.box
        classes = {p.category for p in pair.task.subject_parts().values()}
        for photo, view in (
            ("initial", adjustment.steps[0].view),
            ("final", adjustment.steps[adjustment.best].view),
        ):
            metres, degrees = pose_error(view.T_world_camera, pair.reference.T_world_camera)
            rows.append(
                {
                    "matcher": label,
                    "scene": pair.preset,
                    "pair": pair.name,
                    "photo": photo,
                    "pose_error_m": metres,
                    "pose_error_deg": degrees,
                    "layout_iou": layout_iou(pair.reference, view, box, classes),
                    "keypoint_error_px": pair.keypoint_error(view, adjustment.reference),
                    "steps": len(adjustment.steps) - 1 if photo == "final" else 0,
                    "moved": bool(photo == "final" and adjustment.best > 0),
                    "first_step": adjustment.steps[0].move_message if photo == "final" else "",
                }
            )
    return rows, adjustment


def summarise(rows: list[dict], label: str) -> tuple[dict, dict]:
    """``(metrics, test rows)`` of one matcher's rows: mean scores of the final photos and
    the paired tests of each score against the initial views (IoU: larger is better)."""
    initial = [r for r in rows if r["photo"] == "initial"]
    final = [r for r in rows if r["photo"] == "final"]
    metrics = {f"final/{label}/{c}": float(np.nanmean([r[c] for r in final])) for c in SCORES}
    metrics[f"moved/{label}"] = float(np.mean([r["moved"] for r in final]))
    tests = {}
    for column in SCORES:
        sign = -1.0 if column == "layout_iou" else 1.0
        test = paired_test([sign * r[column] for r in initial], [sign * r[column] for r in final])
        tests[column] = test
        metrics[f"better_pairs/{label}/{column}"] = float(test["better"])
        metrics[f"tested_pairs/{label}/{column}"] = float(test["pairs"])  # better's trials
        metrics[f"sign_p/{label}/{column}"] = test["sign_p"]
    return metrics, tests


def _settings(estimator, threshold_px, scale_thresholds, width, k, steps, patience) -> dict:
    tau = scale_threshold(threshold_px, width, scale_thresholds)
    chosen = "none" if estimator == "none" else (estimator, tau)
    return {"estimator": chosen, "k": k, "steps": steps, "patience": patience}


def _test_rows(tests: dict, **labels) -> list[dict]:
    return [
        {**labels, "score": column, **{k: v for k, v in t.items()}} for column, t in tests.items()
    ]


class ViewMatch:
    """Camera-pose error, layout IoU and keypoint error of the final photo against the
    initial view, for each matcher, with paired tests.

    Args:
        matchers: the matchers to run on the same pairs (``sift``, ``dino``; ``oracle`` is
            the semantic oracle, shown beside them and never as a headline).
        estimator, threshold_px, scale_thresholds: PnP's robust estimator (as in
            ``photobot.keypoints``).
        k, steps, patience: correspondences per step, camera moves at most, and the early
            stop (2 in the dissertation).
        study: the pairs (as in ``photobot.ransac``; its ``matcher`` is not used here).
    """

    needs = Needs(simulator=True)
    caption = (
        "Camera pose, layout and keypoint error of the final photo against the initial view, "
        "per matcher, with paired tests over pairs (the oracle is the semantic oracle, a "
        "stand-in shown beside the matchers, never a headline)."
    )
    headline = {
        "initial/keypoint_error_px": "baseline: the initial view [px]",
        "final/sift/keypoint_error_px": "keypoint error of SIFT's final photo [px]",
        "final/dino/keypoint_error_px": "keypoint error of DINO's final photo [px]",
        "initial/layout_iou": "baseline: layout IoU of the initial view with the reference",
        "final/sift/layout_iou": "layout IoU of SIFT's final photo",
        "final/dino/layout_iou": "layout IoU of DINO's final photo",
    }

    def __init__(
        self,
        matchers: list[MatcherName] = ["sift", "dino", "oracle"],  # noqa: B006 (validated copy)
        estimator: Literal["none", "ransac", "magsac"] = "magsac",
        threshold_px: PositiveFloat = 50.0,
        scale_thresholds: bool = True,
        k: Annotated[int, Gt(3)] = 30,
        steps: PositiveInt = 8,
        patience: PositiveInt = 2,
        study: PairStudy = PairStudy(),  # noqa: B008 (frozen)
    ):
        self.matchers = list(dict.fromkeys(matchers))
        study.check_weights(self.matchers)
        self.settings = _settings(
            estimator, threshold_px, scale_thresholds, study.width, k, steps, patience
        )
        self.study = study

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        pairs = self.study.pairs(ctx)
        seed = int(rng(ctx, "runs").integers(2**20))  # x 1000 + step < 2^31
        rows, tests, metrics = [], [], {}
        for name in track(ctx, self.matchers, "matchers"):
            found, example = view_match_rows(
                pairs, self.study.feature_matcher(seed, name), name, self.study, self.settings, seed
            )
            save_figure(ctx, adjustment_figure(example, f"{pairs[-1].name}, {name}"), name)
            if not rows:  # the initial view does not depend on the matcher
                initial = [r for r in found if r["photo"] == "initial"]
                metrics.update(
                    {f"initial/{c}": float(np.nanmean([r[c] for r in initial])) for c in SCORES}
                )
            scores, checks = summarise(found, name)
            metrics.update(scores)
            tests += _test_rows(checks, matcher=name)
            rows += found
        what = self.study.describe(len(pairs), matcher="each")
        write_table(
            rows, ctx.output_dir, "view_match", title=f"Initial view vs final photo, {what}"
        )
        write_table(
            tests,
            ctx.output_dir,
            "view_match_tests",
            title=f"Final photo vs initial view, paired over {len(pairs)} pairs (sign test, "
            "Wilcoxon signed-rank); IoU compared as larger-is-better",
        )
        return metrics


class ReferenceStyles:
    """Section 6.4.4's paintings as an evaluation: view match with restyled references.

    The same pairs, their references turned into another medium
    (:mod:`~robossl_photobot.styles`), matched by each matcher; every style's final photos
    are scored as in ``photobot.view_match`` and tested against the initial views.

    Args:
        styles: the references' media (``none`` is the unstyled baseline).
        matchers, estimator, threshold_px, scale_thresholds, k, steps, patience, study:
            as ``photobot.view_match``.
    """

    needs = Needs(simulator=True)
    caption = (
        "View match with references restyled into another medium (section 6.4.4's "
        "paintings): keypoint error and layout of the final photo per style and matcher, "
        "against the initial view (the oracle is a stand-in, never a headline)."
    )
    headline = {
        "final/none/sift/keypoint_error_px": "SIFT, unstyled reference: final photo [px]",
        "final/*/sift/keypoint_error_px": "SIFT, that style's reference: final photo [px]",
        "final/none/dino/keypoint_error_px": "DINO, unstyled reference: final photo [px]",
        "final/*/dino/keypoint_error_px": "DINO, that style's reference: final photo [px]",
    }

    def __init__(
        self,
        styles: list[Style] = list(STYLES),  # noqa: B006, B008 (validated copy)
        matchers: list[MatcherName] = ["sift", "dino", "oracle"],  # noqa: B006 (validated copy)
        estimator: Literal["none", "ransac", "magsac"] = "magsac",
        threshold_px: PositiveFloat = 50.0,
        scale_thresholds: bool = True,
        k: Annotated[int, Gt(3)] = 30,
        steps: PositiveInt = 8,
        patience: PositiveInt = 2,
        study: PairStudy = PairStudy(),  # noqa: B008 (frozen)
    ):
        self.styles, self.matchers = list(dict.fromkeys(styles)), list(dict.fromkeys(matchers))
        study.check_weights(self.matchers)
        self.settings = _settings(
            estimator, threshold_px, scale_thresholds, study.width, k, steps, patience
        )
        self.study = study

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        pairs = self.study.pairs(ctx)
        seed = int(rng(ctx, "runs").integers(2**20))
        rows, tests, metrics = [], [], {}
        with progress(ctx, len(self.styles) * len(self.matchers), "style x matcher") as advance:
            for style in self.styles:
                styled = [_restyled(p, style) for p in pairs]
                for name in self.matchers:
                    matcher = self.study.feature_matcher(seed, name)
                    found, example = view_match_rows(
                        styled, matcher, name, self.study, self.settings, seed
                    )
                    save_figure(
                        ctx,
                        adjustment_figure(example, f"{style}: {styled[-1].name}, {name}"),
                        f"{style}_{name}",
                    )
                    for row in found:
                        row["style"] = style
                    scores, checks = summarise(found, f"{style}/{name}")
                    metrics.update(scores)
                    tests += _test_rows(checks, style=style, matcher=name)
                    rows += found
                    advance(1)
        what = self.study.describe(len(pairs), matcher="each")
        write_table(rows, ctx.output_dir, "reference_styles", title=f"Restyled references, {what}")
        write_table(
            tests,
            ctx.output_dir,
            "reference_styles_tests",
            title=f"Final photo vs initial view per style, paired over {len(pairs)} pairs",
        )
        return metrics


def _restyled(pair: Pair, style: Style) -> Pair:
    """``pair`` with its reference photo in ``style`` (its ground truth unchanged)."""
    ref = pair.reference
    image = View(
        stylise(ref.rgb, style), ref.depth, ref.segmentation, ref.names, ref.T_world_camera
    )
    return dataclasses.replace(pair, reference=image)
