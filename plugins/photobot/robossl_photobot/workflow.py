"""The user interaction workflow of section 6.3.1 as one run, from a query to a photo.

1. The user's query, and the robot's view of a studio scene from the arm's home pose.
2. Objects and people in the view, from the segmentation render: a **perfect detector**
   (a stand-in for Detic; no detection errors).
3. Reference suggestion from the gallery (embedding top m, offline re-rank to m*).
4. The user picks a suggestion: the first one here.
5. The person imitates it: with a mannequin in the scene, it strikes the suggested photo's
   pose (its emotion archetype and pose parameters, from the photo's caption inputs:
   the perfect imitation a cooperative user aims at).
6. View adjustment to the suggested photo with the chosen matcher (MAGSAC++, two-step stop).
7. The photo, cropped to the reference's aspect ratio.

It writes ``workflow.png`` (query, suggested reference, view before, photo after) and
``workflow.json``: what was detected and suggested, what the arm did, and the
``view_match`` scores (keypoint error, camera pose error and layout IoU against the
suggested photo) of the view before and the photo after. The scores read the suggested
photo's ground truth (its sidecar), which the loop itself never reads.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robossl.errors import ConfigError
from robossl_photobot.camera import pose_error, project
from robossl_photobot.gallery import Gallery, GalleryImage
from robossl_photobot.studio import View

__all__ = ["WorkflowResult", "detect", "run_workflow", "strike_pose"]

#: segments a detector would not report as objects of the scene
_NOT_OBJECTS = ("background", "robot", "table", "chair", "person")


@dataclass
class WorkflowResult:
    """What one run of the workflow did and scored (written to ``workflow.json``)."""

    query: str
    detected_objects: list[str]
    detected_people: int
    suggestions: list[str]
    reference: str
    posed: str
    matcher: str
    steps: int
    moves: list[str]
    scores: dict[str, dict[str, float]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "query": self.query,
            "detector": "segmentation render (a perfect detector)",
            "detected": {"objects": self.detected_objects, "people": self.detected_people},
            "suggestions": self.suggestions,
            "reference": self.reference,
            "person": self.posed,
            "matcher": self.matcher,
            "steps": self.steps,
            "moves": self.moves,
            "view_match": self.scores,
        }


def detect(view: View) -> tuple[list[str], int]:
    """Objects (one entry per instance seen) and people in ``view``, read from its
    segmentation render: a perfect detector."""
    seen = [int(i) for i in np.unique(view.segmentation)]
    names = [view.names[i] for i in seen if i in view.names]
    objects = sorted(n for n in names if n not in _NOT_OBJECTS)
    return objects, int("person" in names)


def strike_pose(task, physics, photo: GalleryImage) -> str:
    """Pose the scene's mannequin as the person in ``photo``; says what was done."""
    from robossl_photobot.entities.mannequin import pose_angles

    info = photo.caption_inputs
    pose = dict(info.get("pose") or {})
    if task.mannequin is None:
        return "no person in the scene"
    if not pose or info.get("emotion") in (None, "none"):
        return "the suggested photo has no person; the person keeps the scene's pose"
    archetype = pose.pop("archetype")
    task.mannequin.set_pose(physics, pose_angles(info["emotion"], archetype, pose))
    physics.forward()
    return f"struck the suggested photo's pose ({info['emotion']}, {archetype})"


def _reference_view(photo: GalleryImage) -> tuple[View, dict[str, np.ndarray], np.ndarray]:
    """The suggested photo as a :class:`View` (segmentation from its masks), its keypoints
    in pixels (those it sees) and its ``K``."""
    truth = photo.ground_truth
    if not truth or "T_world_camera" not in truth:
        raise ConfigError(
            f"the suggested photo {photo.name} has no ground truth in its sidecar, so the "
            "view_match scores cannot be computed; use a generated gallery "
            "(robossl_photobot.gallery.generate_gallery) or add `ground_truth` to the sidecar."
        )
    masks = photo.masks()
    names = dict(enumerate(sorted(masks)))
    segmentation = np.zeros((photo.height, photo.width), np.int32)
    for index, name in names.items():
        segmentation[masks[name]] = index
    rgb = photo.rgb()
    view = View(
        rgb,
        np.zeros(rgb.shape[:2], np.float32),
        segmentation,
        names,
        np.array(truth["T_world_camera"]),
    )
    visible = truth.get("visible", {})
    points = {
        n: np.array(uv) for n, uv in truth.get("keypoints_px", {}).items() if visible.get(n, True)
    }
    return view, points, np.array(truth["K"])


def _scores(task, physics, view: View, reference: View, ref_points, padded) -> dict[str, float]:
    from robossl_photobot.evaluators.view_match import layout_iou

    keypoints = task.keypoints(physics)
    names = [n for n in ref_points if n in keypoints]
    if names:
        target = padded.to_padded(np.array([ref_points[n] for n in names]))
        now, _ = project(
            np.array([keypoints[n] for n in names]), task.intrinsics(), view.T_world_camera
        )
        distance = np.linalg.norm(target - now, axis=1)
        keypoint = float(
            np.where(np.isfinite(distance), distance, np.hypot(*view.rgb.shape[:2])).mean()
        )
    else:
        keypoint = float("nan")
    metres, degrees = pose_error(view.T_world_camera, reference.T_world_camera)
    return {
        "keypoint_error_px": keypoint,
        "pose_error_m": float(metres),
        "pose_error_deg": float(degrees),
        "layout_iou": layout_iou(reference, view, padded.box),
        "shared_keypoints": float(len(names)),
    }


def run_workflow(
    query: str,
    env,
    gallery: Gallery,
    matcher,
    matcher_name: str,
    out_dir: str | Path,
    *,
    k: int = 30,
    steps: int = 8,
    magsac_max_px: float = 50.0,
    seed: int = 0,
) -> WorkflowResult:
    """Steps 1-7 of section 6.3.1 in the studio ``env`` (module docstring); writes
    ``workflow.png`` and ``workflow.json`` into ``out_dir``."""
    from robossl_photobot.adjust import adjust_view
    from robossl_photobot.rerank import OfflineReranker
    from robossl_photobot.retrieval import ReferenceIndex, suggest

    task, physics = env.task, env.physics
    before = task.view(physics)
    objects, people = detect(before)
    names = [image.name for image in gallery]
    index = ReferenceIndex.from_caption_inputs(names, [image.caption_inputs for image in gallery])
    picks = suggest(query, index, objects=objects, people=people, reranker=OfflineReranker())
    photo = gallery[names.index(picks[0].name)]
    posed = strike_pose(task, physics, photo)
    reference, ref_points, _ = _reference_view(photo)
    tau = magsac_max_px * task.width / 640  # the dissertation's px at 640 wide, in ours
    adjustment = adjust_view(
        task,
        physics,
        reference.rgb,
        matcher,
        ("magsac", tau),
        k=k,
        max_steps=steps,
        patience=2,
        random_state=seed,
    )
    padded = adjustment.reference
    first, best = adjustment.steps[0], adjustment.steps[adjustment.best]
    scores = {
        "before (suggestion only)": _scores(
            task, physics, first.view, reference, ref_points, padded
        ),
        "after (adjusted photo)": _scores(task, physics, best.view, reference, ref_points, padded),
    }
    result = WorkflowResult(
        query,
        objects,
        people,
        [p.name for p in picks],
        photo.name,
        posed,
        matcher_name,
        len(adjustment.steps) - 1,
        [s.move_message for s in adjustment.steps if s.move_message],
        scores,
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "workflow.json").write_text(json.dumps(result.to_json(), indent=1))
    figure = workflow_figure(query, photo.rgb(), first.view.rgb, adjustment.photo, result)
    figure.savefig(out / "workflow.png", dpi=120, bbox_inches="tight")
    return result


def workflow_figure(query: str, reference, before, after, result: WorkflowResult):
    """Query | suggested reference | view before | photo after, scores in the titles."""
    import matplotlib

    matplotlib.use("Agg")
    import textwrap

    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(13, 3.4))
    person = textwrap.fill(f"person: {result.posed}", 34)
    asked = textwrap.fill(f"query: {query!r}", 34)
    axes[0].text(
        0.02,
        0.5,
        f"{asked}\n\ndetected (segmentation render,\na perfect detector):\n"
        f"{', '.join(result.detected_objects) or 'no objects'}; people {result.detected_people}"
        f"\n\n{person}\nmatcher: {result.matcher}",
        fontsize=8,
        va="center",
        wrap=True,
    )
    before_scores = result.scores["before (suggestion only)"]
    after_scores = result.scores["after (adjusted photo)"]
    panels = [
        (reference, f"suggested reference {result.reference}"),
        (
            before,
            f"view before, {before_scores['keypoint_error_px']:.1f} px, "
            f"IoU {before_scores['layout_iou']:.2f}",
        ),
        (
            after,
            f"photo after ({result.steps} steps), {after_scores['keypoint_error_px']:.1f} px, "
            f"IoU {after_scores['layout_iou']:.2f}",
        ),
    ]
    for ax, (image, label) in zip(axes[1:], panels, strict=True):
        ax.imshow(image)
        ax.set_title(label, fontsize=8)
    for ax in axes:
        ax.axis("off")
    return fig
