"""``photobot.keypoints`` (Fig 6.9): keypoint error per adjustment step for each number k of
correspondences, with one robust estimator (MAGSAC++ by default, as in the dissertation)."""

from __future__ import annotations

from typing import Annotated, Literal

from annotated_types import Gt

from robossl.evaluation import EvalContext, Needs, save_figure, write_table
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.evaluators.figures import adjustment_figure, curves_figure
from robossl_photobot.evaluators.pairs import PairStudy, scale_threshold
from robossl_photobot.evaluators.steps import Setting, curve_metrics, curve_rows, scene_of_rows

__all__ = ["KeypointCount"]


class KeypointCount:
    """Fig 6.9: mean keypoint error per step for k in ``ks``.

    Args:
        ks: numbers of correspondences per step (the dissertation: 10 to 50).
        estimator, threshold_px: the robust estimator (``magsac`` max threshold or ``ransac``
            tau, px at 640 px width; ``none`` ignores the threshold).
        scale_thresholds: restate the threshold for the render width (x width / 640).
        study: the pairs and their matcher (as in ``photobot.ransac``).
    """

    needs = Needs(simulator=True)
    caption = "Keypoint error per adjustment step by number of correspondences k (Fig. 6.9)."
    headline = {
        "initial_px": "keypoint error before adjusting [px]",
        "final_px/*": "keypoint error after the last step, per k [px]",
    }

    def __init__(
        self,
        ks: list[Annotated[int, Gt(3)]] = [10, 20, 30, 40, 50],  # noqa: B006 (validated copy)
        estimator: Literal["none", "ransac", "magsac"] = "magsac",
        threshold_px: PositiveFloat = 50.0,
        scale_thresholds: bool = True,
        repeats: PositiveInt = 3,
        steps: PositiveInt = 8,
        study: PairStudy = PairStudy(),  # noqa: B008 (frozen)
    ):
        self.ks = list(ks)
        tau = scale_threshold(threshold_px, study.width, scale_thresholds)
        self.estimator = "none" if estimator == "none" else (estimator, tau)
        self.label = "none" if estimator == "none" else f"{estimator}_{threshold_px:g}"
        self.scale_thresholds, self.width = scale_thresholds, study.width
        self.repeats, self.steps = repeats, steps
        self.study = study
        study.check_weights([study.matcher])

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        settings = [Setting(f"k={k}", self.estimator, k) for k in self.ks]
        pairs, curves, examples = self.study.error_curves(ctx, settings, self.repeats, self.steps)
        scaled = f", threshold x {self.width}/640" if self.scale_thresholds else ""
        what = f"{self.label}{scaled}, {self.study.describe(len(pairs), self.repeats)}"
        scenes = scene_of_rows(pairs, self.repeats)
        write_table(
            curve_rows(curves, "k", scenes),
            ctx.output_dir,
            "keypoints",
            title=f"Fig 6.9: mean keypoint error per step by number of correspondences; {what}",
        )
        save_figure(ctx, curves_figure(curves, f"Fig 6.9 ({what})", scenes), "keypoints")
        last = settings[-1].label
        save_figure(ctx, adjustment_figure(examples[last], f"{pairs[0].name}, {last}"), "example")
        return curve_metrics(curves, scenes, lambda label: label.replace("=", ""))
