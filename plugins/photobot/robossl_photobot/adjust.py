"""Iterative view adjustment (section 6.3.5): view -> match -> PnP -> move, until no gain.

Correspondences improve as the camera nears the reference's viewpoint, so one PnP step is
followed by more: each step renders the view, matches it to the padded reference, solves
for the camera pose and moves the arm there. The loop stops when the mean pixel distance
between the matched keypoints has not improved for ``patience`` steps (two in the paper),
or after ``max_steps`` moves; a step whose PnP fails leaves the camera where it is (as the
robot did). The photo is the best step's view (least keypoint distance) cropped back to
the reference's aspect ratio.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robossl_photobot.matchers import Matcher, Matches
from robossl_photobot.pnp import (
    Estimator,
    PaddedReference,
    ViewSolution,
    crop_photo,
    pad_reference,
    solve_view,
)

__all__ = ["Adjustment", "Step", "adjust_view"]


@dataclass(frozen=True)
class Step:
    """One observed view: its matches, the PnP solution from it, and what it scored.

    ``keypoint_distance_px`` is the mean distance between the matched points of the padded
    reference and the view (the loop's own stopping signal, NaN without matches);
    ``error_px`` the ground-truth error when a ``truth`` was given (else NaN);
    ``move_message`` what the arm did after this view (empty for the last view).
    """

    view: object
    matches: Matches
    solution: ViewSolution
    keypoint_distance_px: float
    error_px: float
    move_message: str


@dataclass(frozen=True)
class Adjustment:
    """All views of one run (the initial one first), the best one and the final photo."""

    steps: list[Step]
    best: int
    photo: np.ndarray
    reference: PaddedReference

    @property
    def errors_px(self) -> list[float]:
        """Ground-truth error per view (NaN without a ``truth``)."""
        return [s.error_px for s in self.steps]


def adjust_view(
    task,
    physics,
    reference: np.ndarray,
    matcher: Matcher,
    estimator: Estimator = ("magsac", 50.0),
    k: int = 30,
    max_steps: int = 8,
    patience: int | None = 2,
    truth: Callable[[object, PaddedReference], float] | None = None,
    random_state: int = 0,
) -> Adjustment:
    """Move the studio's camera until its view matches ``reference``'s layout.

    Args:
        task, physics: the studio (``make_studio(...).task`` / ``.physics``).
        reference: RGB reference photo of any size; padded to the camera's image size.
        matcher: correspondences between the padded reference and each view.
        estimator: PnP's robust estimator (see :func:`~robossl_photobot.pnp.solve_view`).
        k: correspondences per step.
        max_steps: camera moves at most (views = moves + 1).
        patience: stop after this many views without a smaller keypoint distance; None
            runs all ``max_steps`` (the fixed-length runs of Figs 6.8 and 6.9).
        truth: ``truth(view, padded_reference) -> error_px`` scores each view against
            ground truth (evaluation only; the loop never reads it).
        random_state: seeds the robust estimator, one stream per step.
    """
    K = task.intrinsics()
    view = task.view(physics)
    padded = pad_reference(reference, *view.rgb.shape[:2])
    steps: list[Step] = []
    best, since_best = 0, 0
    for index in range(max_steps + 1):
        matches = matcher.match(padded.image, view.rgb, k)
        solution = solve_view(
            matches.points_a,
            matches.points_b,
            view.depth,
            K,
            view.T_world_camera,
            estimator,
            random_state=random_state * 1_000 + index,
        )
        distance = (
            float(np.linalg.norm(matches.points_a - matches.points_b, axis=1).mean())
            if len(matches)
            else float("nan")
        )
        error = float("nan") if truth is None else float(truth(view, padded))
        last = index == max_steps
        message = ""
        if not last:
            message = solution.message
            if solution.ok:
                message = task.move_camera(physics, solution.T_world_camera_target).message
        steps.append(Step(view, matches, solution, distance, error, message))
        if index and np.isfinite(distance):
            if (
                np.isnan(steps[best].keypoint_distance_px)
                or distance < steps[best].keypoint_distance_px
            ):
                best, since_best = index, 0
            else:
                since_best += 1
        if last or (patience is not None and since_best >= patience):
            break
        view = task.view(physics)
    return Adjustment(steps, best, crop_photo(steps[best].view.rgb, padded), padded)
