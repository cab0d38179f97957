"""``photobot.view_match``: how close the final photo comes to the reference, against the
"reference suggestion only" baseline (the initial view), our stand-in for Fig 6.6b's study.

The dissertation asked people which photo matched the reference better. With ground truth we
measure it: the camera pose error to the reference's camera (metres, degrees) and the layout
agreement, the mean IoU over the reference's object classes (and the person) of their masks
in the reference and in the photo cropped to the reference's box. The adjustment runs as the
robot would, stopping after ``patience`` steps without a smaller keypoint distance.
"""

from __future__ import annotations

from typing import Annotated, Literal

import cv2
import numpy as np
from annotated_types import Gt

from robossl.evaluation import EvalContext, Needs, rng, save_figure, track, write_table
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.camera import pose_error
from robossl_photobot.evaluators.figures import adjustment_figure
from robossl_photobot.evaluators.pairs import PairStudy, run_adjustment, scale_threshold
from robossl_photobot.studio import View

__all__ = ["ViewMatch", "layout_iou"]

#: segments that are not layout: the room, and the arm (never in the reference's scene)
_NOT_LAYOUT = ("background", "robot")


def layout_iou(reference: View, view: View, box: tuple[int, int, int, int]) -> float:
    """Mean IoU of class masks: the reference's classes against ``view`` cropped to ``box``
    (the reference's place in the padded image) and scaled to the reference's size."""
    x0, y0, x1, y1 = box
    h, w = reference.segmentation.shape
    crop = view.segmentation[y0:y1, x0:x1].astype(np.int32)
    crop = cv2.resize(crop, (w, h), interpolation=cv2.INTER_NEAREST)
    scores = []
    for name in sorted(set(reference.names.values()) - set(_NOT_LAYOUT)):
        ref_mask = np.isin(
            reference.segmentation, [i for i, n in reference.names.items() if n == name]
        )
        mask = np.isin(crop, [i for i, n in view.names.items() if n == name])
        union = (ref_mask | mask).sum()
        if ref_mask.any():
            scores.append((ref_mask & mask).sum() / union)
    return float(np.mean(scores)) if scores else float("nan")


class ViewMatch:
    """Camera-pose error and layout IoU of the final photo vs the initial view.

    Args:
        estimator, threshold_px, scale_thresholds: PnP's robust estimator (as in
            ``photobot.keypoints``).
        k, steps, patience: correspondences per step, camera moves at most, and the early
            stop (2 in the dissertation).
        study: the pairs and their matcher (as in ``photobot.ransac``).
    """

    needs = Needs()
    caption = (
        "Camera pose, layout and keypoint error of the final photo against the initial view "
        "of reference suggestion only (our stand-in for Fig. 6.6b's study)."
    )
    headline = {
        "final/keypoint_error_px": "keypoint error of the final photo [px]",
        "initial/keypoint_error_px": "baseline: the initial view [px]",
        "final/layout_iou": "layout IoU of the final photo with the reference",
        "initial/layout_iou": "baseline: the initial view",
    }

    def __init__(
        self,
        estimator: Literal["none", "ransac", "magsac"] = "magsac",
        threshold_px: PositiveFloat = 50.0,
        scale_thresholds: bool = True,
        k: Annotated[int, Gt(3)] = 30,
        steps: PositiveInt = 8,
        patience: PositiveInt = 2,
        study: PairStudy = PairStudy(),  # noqa: B008 (frozen)
    ):
        tau = scale_threshold(threshold_px, study.width, scale_thresholds)
        self.estimator = "none" if estimator == "none" else (estimator, tau)
        self.k, self.steps, self.patience = k, steps, patience
        self.study = study

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        pairs = self.study.pairs(ctx)
        seed = int(rng(ctx, "runs").integers(2**20))  # x 1000 + step < 2^31
        matcher = self.study.feature_matcher(seed)
        rows = []
        for i, pair in enumerate(track(ctx, pairs, "pairs")):
            adjustment = run_adjustment(
                pair,
                matcher,
                self.estimator,
                k=self.k,
                steps=self.steps,
                outlier_rate=self.study.outlier_rate,
                seed=seed,
                patience=self.patience,
            )
            if i == 0:
                save_figure(ctx, adjustment_figure(adjustment, pair.name), "example")
            box = adjustment.reference.box
            for photo, view in (
                ("initial view (suggestion only)", adjustment.steps[0].view),
                ("final photo (adjusted)", adjustment.steps[adjustment.best].view),
            ):
                metres, degrees = pose_error(view.T_world_camera, pair.reference.T_world_camera)
                rows.append(
                    {
                        "pair": pair.name,
                        "photo": photo,
                        "pose_error_m": metres,
                        "pose_error_deg": degrees,
                        "layout_iou": layout_iou(pair.reference, view, box),
                        "keypoint_error_px": pair.keypoint_error(view, adjustment.reference),
                        "steps": len(adjustment.steps) - 1 if photo.startswith("final") else 0,
                    }
                )
        write_table(
            rows,
            ctx.output_dir,
            "view_match",
            title=(
                "Final photo vs the suggestion-only initial view, "
                f"{self.study.describe(len(pairs))}"
            ),
        )
        metrics = {}
        for prefix, photo in (("initial", "initial"), ("final", "final")):
            chosen = [r for r in rows if r["photo"].startswith(photo)]
            for column in ("pose_error_m", "pose_error_deg", "layout_iou", "keypoint_error_px"):
                metrics[f"{prefix}/{column}"] = float(np.nanmean([r[column] for r in chosen]))
        return metrics
