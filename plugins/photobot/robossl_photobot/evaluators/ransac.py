"""``photobot.ransac`` (Fig 6.8): keypoint error per adjustment step for each robust estimator.

PnP with no robust estimator, RANSAC with fixed inlier thresholds tau and MAGSAC++ with only a
maximum threshold, run for a fixed number of steps on reference/scene pairs (section 6.4.2),
each pair repeated with other estimator (and oracle outlier) seeds. The dissertation's tau
values are pixels of 640 px wide images; ``scale_thresholds`` restates them for the render
width (tau * width / 640), since a 50 px threshold is 40 % of a 128 px image.
"""

from __future__ import annotations

from typing import Annotated

from annotated_types import Gt

from robossl.evaluation import EvalContext, Needs, save_figure, write_table
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.evaluators.figures import adjustment_figure, curves_figure
from robossl_photobot.evaluators.pairs import PairStudy, scale_threshold
from robossl_photobot.evaluators.steps import Setting, curve_metrics, curve_rows, scene_of_rows

__all__ = ["RobustEstimators"]


class RobustEstimators:
    """Fig 6.8: mean keypoint error per step, no estimator vs RANSAC(tau) vs MAGSAC++.

    Args:
        repeats: runs per pair with other seeds.
        steps: camera moves per run (fixed, no early stop).
        k: correspondences per step.
        taus: RANSAC inlier thresholds, px at 640 px width.
        magsac_max_px: MAGSAC++'s maximum threshold, px at 640 px width.
        scale_thresholds: restate the thresholds for the render width (x width / 640).
        study: the pairs and their matcher (:class:`~robossl_photobot.evaluators.pairs.
            PairStudy`; the config node ``study``).
    """

    needs = Needs(simulator=True)
    caption = (
        "Keypoint error per adjustment step for each robust estimator (Fig. 6.8), from the "
        "same pairs and seeds."
    )
    headline = {
        "initial_px": "keypoint error before adjusting [px]",
        "final_px/*": "keypoint error after the last step, per estimator [px]",
    }

    def __init__(
        self,
        repeats: PositiveInt = 3,
        steps: PositiveInt = 8,
        k: Annotated[int, Gt(3)] = 30,
        taus: list[PositiveFloat] = [5.0, 10.0, 50.0, 200.0],  # noqa: B006 (validated copy)
        magsac_max_px: PositiveFloat = 50.0,
        scale_thresholds: bool = True,
        study: PairStudy = PairStudy(),  # noqa: B008 (frozen)
    ):
        self.repeats, self.steps, self.k = repeats, steps, k
        self.taus, self.magsac_max_px = list(taus), magsac_max_px
        self.scale_thresholds, self.width = scale_thresholds, study.width
        self.study = study
        study.check_weights([study.matcher])

    def settings(self) -> list[Setting]:
        """The lines of the figure, labelled by the dissertation's (640 px) thresholds."""

        def px(tau: float) -> float:
            return scale_threshold(tau, self.width, self.scale_thresholds)

        lines = [Setting("none", "none", self.k)]
        lines += [Setting(f"ransac_{t:g}", ("ransac", px(t)), self.k) for t in self.taus]
        lines.append(
            Setting(f"magsac_{self.magsac_max_px:g}", ("magsac", px(self.magsac_max_px)), self.k)
        )
        return lines

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        settings = self.settings()
        pairs, curves, examples = self.study.error_curves(ctx, settings, self.repeats, self.steps)
        scaled = f", thresholds x {self.width}/640" if self.scale_thresholds else ""
        what = f"k = {self.k}, {self.study.describe(len(pairs), self.repeats)}{scaled}"
        scenes = scene_of_rows(pairs, self.repeats)
        write_table(
            curve_rows(curves, "estimator", scenes),
            ctx.output_dir,
            "ransac",
            title=f"Fig 6.8: mean keypoint error per step by robust estimator; {what}",
        )
        save_figure(ctx, curves_figure(curves, f"Fig 6.8 ({what})", scenes), "ransac")
        magsac = settings[-1].label
        save_figure(
            ctx, adjustment_figure(examples[magsac], f"{pairs[0].name}, {magsac}"), "example"
        )
        return curve_metrics(curves, scenes, lambda label: label)
