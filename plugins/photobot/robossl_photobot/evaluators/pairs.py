"""Reference/scene pairs of section 6.4.2 and their ground truth, shared by the evaluators.

A pair is the studio scene the robot is in (its camera starts at the arm's home pose: the
"reference suggestion only" view) and a reference photo: a render of the same preset, from
another seed for a cross-scene pair (other instances, colours, a jittered layout) or the
same seed for a same-scene one, taken from a reachable camera pose a few centimetres and
degrees from home. The reference is rendered square while the robot's camera is wider
(4:3 by default), so :func:`~robossl_photobot.pnp.pad_reference` always pads; with equal
heights and field of view the padded reference is exactly what the robot's camera would see
from the reference pose, so a perfect adjustment scores 0 px on a same-scene pair.

Ground truth (evaluation only, the adjustment loop never reads it):

- the **keypoint error** of a view: the mean pixel distance between the labelled keypoints
  (object centres, the person's head and hands) in the padded reference and the same-named
  keypoints of the robot's scene in the view, over those inside the reference;
- the **true match** of a reference pixel: its surface point (reference depth and pose)
  seen from the current camera, kept only where the current scene has a surface there
  within ``surface_tol_m`` (same-scene: not occluded; cross-scene: the layouts agree there).
  It feeds the oracle matcher and scores the other matchers (:func:`correct_share`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import cv2
import numpy as np
import torch
from annotated_types import Gt

from robossl.checkpoints import checksum_path
from robossl.errors import ConfigError
from robossl.validation import PositiveInt, Probability
from robossl_photobot.adjust import Adjustment, adjust_view
from robossl_photobot.camera import back_project, project, sample_depth
from robossl_photobot.correspondences import DinoMatcher, Matcher, OracleMatcher, SiftMatcher
from robossl_photobot.pnp import PaddedReference, pad_reference
from robossl_photobot.studio import View, make_studio
from robossl_photobot.vit import build_vit, load_checkpoint

__all__ = [
    "Pair",
    "PairStudy",
    "feature_matcher",
    "make_pairs",
    "oracle_matcher",
    "run_adjustment",
    "scale_threshold",
    "true_matches",
]

PRESETS = (
    "mug_and_book",
    "plate_and_utensils",
    "mug_and_book_distractors",
    "plate_and_utensils_distractors",
)


@dataclass
class Pair:
    """One reference and the scene to photograph (see the module docstring)."""

    name: str
    env: object
    reference: View
    reference_K: np.ndarray
    reference_keypoints_px: dict[str, np.ndarray]
    keypoints: dict[str, np.ndarray]
    home: np.ndarray

    @property
    def home_view_shape(self) -> tuple[int, int]:
        """``(height, width)`` of the robot camera's images."""
        return self.task.height, self.task.width

    @property
    def task(self):
        """The robot's studio task."""
        return self.env.task

    @property
    def physics(self):
        """The robot's studio physics."""
        return self.env.physics

    def restart(self) -> None:
        """Camera back at the initial (suggestion-only) pose."""
        self.env.reset()

    def keypoint_error(self, view: View, padded: PaddedReference) -> float:
        """Mean pixel distance of the shared labelled keypoints (``adjust_view``'s truth);
        a keypoint behind the camera counts as the image diagonal, so a PnP that throws the
        camera off the scene scores badly instead of dropping out of the mean."""
        K = self.task.intrinsics()
        names = [n for n in self.reference_keypoints_px if n in self.keypoints]
        target = padded.to_padded(np.array([self.reference_keypoints_px[n] for n in names]))
        now, _ = project(np.array([self.keypoints[n] for n in names]), K, view.T_world_camera)
        distance = np.linalg.norm(target - now, axis=1)
        return float(
            np.where(np.isfinite(distance), distance, np.hypot(*view.rgb.shape[:2])).mean()
        )


@dataclass(frozen=True)
class PairStudy:
    """What the adjustment evaluators share: their pairs, how they are matched, and a caption.

    Each of ``photobot.ransac``, ``photobot.keypoints`` and ``photobot.view_match`` takes it
    as one config node, ``study``; the core checks its keys against these annotations.

    Attributes:
        num_pairs: reference/scene pairs (cycling through the four object presets).
        matcher: ``oracle`` (true matches with ``outlier_rate`` outliers), ``sift`` or
            ``dino``.
        outlier_rate: the oracle's share of wrong matches.
        dino_weights: ``random``, a checkpoint of ours, or the official ViT-S/8 file.
        cross_scene: reference from another seed of the preset (else the same scene).
        image_size, width: the robot camera's image; reference_width: the reference's
            (same height; narrower, so it is padded).
        ik_samples: GGIK samples per camera move.
    """

    num_pairs: PositiveInt = 4
    matcher: Literal["oracle", "sift", "dino"] = "oracle"
    outlier_rate: Probability = 0.3
    dino_weights: str = "random"
    cross_scene: bool = True
    image_size: PositiveInt = 96
    width: PositiveInt = 128
    reference_width: PositiveInt = 96
    ik_samples: Annotated[int, Gt(1)] = 16

    def pairs(self, ctx) -> list[Pair]:
        """This study's pairs, drawn from the evaluator's ``pairs`` stream."""
        from robossl.evaluation import rng

        seed = int(rng(ctx, "pairs").integers(2**31))
        return make_pairs(
            self.num_pairs,
            seed,
            cross_scene=self.cross_scene,
            image_size=self.image_size,
            width=self.width,
            reference_width=self.reference_width,
            ik_samples=self.ik_samples,
        )

    def error_curves(self, ctx, settings: list, repeats: int, steps: int) -> tuple:
        """``(pairs, curves, examples)``: every setting run ``repeats`` times on each pair.

        Pairs come from the ``pairs`` stream and the runs' seeds from the ``repeats``
        stream, so an evaluator's curves depend on the run seed and its key alone.
        """
        from robossl.evaluation import progress, rng
        from robossl_photobot.evaluators.steps import error_curves  # steps imports this module

        pairs = self.pairs(ctx)
        seeds = rng(ctx, "repeats").integers(2**20, size=repeats)  # x 1000 + step < 2^31
        total = len(settings) * len(pairs) * repeats
        with progress(ctx, total, "runs") as advance:
            curves, examples = error_curves(
                pairs,
                settings,
                self.feature_matcher(int(seeds[0])),
                repeats=repeats,
                steps=steps,
                outlier_rate=self.outlier_rate,
                seeds=seeds,
                advance=advance,
            )
        return pairs, curves, examples

    def feature_matcher(self, seed: int) -> Matcher | None:
        """The configured matcher (None for the oracle, which is built per pair)."""
        return feature_matcher(self.matcher, self.dino_weights, self.image_size, seed)

    def describe(self, count: int, repeats: int | None = None) -> str:
        """``oracle matches (30% outliers), 4 cross-scene pairs x 3 repeats, 96 x 128 px``."""
        matches = f"{self.matcher} matches" + (
            f" ({self.outlier_rate:.0%} outliers)" if self.matcher == "oracle" else ""
        )
        runs = f" x {repeats} repeats" if repeats is not None else ""
        kind = "cross" if self.cross_scene else "same"
        return f"{matches}, {count} {kind}-scene pairs{runs}, {self.image_size} x {self.width} px"


def make_pairs(
    num_pairs: int,
    seed: int,
    *,
    cross_scene: bool = True,
    image_size: int = 96,
    width: int = 128,
    reference_width: int = 96,
    ik_samples: int = 16,
    offset_m: float = 0.12,
    angle_deg: float = 8.0,
    presets: Sequence[str] = PRESETS,
) -> list[Pair]:
    """``num_pairs`` pairs cycling through ``presets``; pair ``i`` uses seeds from ``seed``.

    The reference pose is home moved by ``offset_m`` in a random direction and turned by
    ``angle_deg`` about a random axis; a draw the reference arm cannot reach is redrawn.
    """
    gen = np.random.default_rng(seed)
    pairs = []
    for i in range(num_pairs):
        preset = presets[i % len(presets)]
        scene_seed = int(gen.integers(2**31))
        ref_seed = int(gen.integers(2**31)) if cross_scene else scene_seed
        env = make_studio(image_size, scene_seed, scene=preset, width=width, ik_samples=ik_samples)
        env.reset()
        ref_env = make_studio(
            image_size, ref_seed, scene=preset, width=reference_width, ik_samples=ik_samples
        )
        ref_env.reset()
        home = env.task.camera_pose(env.physics)
        reference = _reference_view(ref_env, home, gen, offset_m, angle_deg)
        K_ref = ref_env.task.intrinsics()
        ref_points = ref_env.task.keypoints(ref_env.physics)
        names = list(ref_points)
        uv, z = project(np.array([ref_points[n] for n in names]), K_ref, reference.T_world_camera)
        h, w = reference.rgb.shape[:2]
        inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        pairs.append(
            Pair(
                f"{preset}/{scene_seed}{'x' + str(ref_seed) if cross_scene else ''}",
                env,
                reference,
                K_ref,
                {n: uv[j] for j, n in enumerate(names) if inside[j]},
                env.task.keypoints(env.physics),
                home,
            )
        )
    return pairs


def _reference_view(ref_env, home, gen, offset_m: float, angle_deg: float) -> View:
    task, physics = ref_env.task, ref_env.physics
    for _ in range(8):
        direction = gen.normal(size=3)
        axis = gen.normal(size=3)
        pose = home.copy()
        pose[:3, 3] += offset_m * direction / np.linalg.norm(direction)
        rotation = cv2.Rodrigues(np.deg2rad(angle_deg) * axis / np.linalg.norm(axis))[0]
        pose[:3, :3] = home[:3, :3] @ rotation
        if task.move_camera(physics, pose).reached:
            return task.view(physics)
    raise ConfigError(
        f"no reachable reference pose within {offset_m} m / {angle_deg} deg of home in 8 draws"
    )


def true_matches(
    pair: Pair, padded: PaddedReference, points: np.ndarray, surface_tol_m: float = 0.03
) -> np.ndarray:
    """Where padded-reference pixels ``(n, 2)`` truly are in the robot's current view.

    NaN where unknown: off the reference, no reference depth, outside the view, or no
    surface of the robot's scene within ``surface_tol_m`` of the point there.
    """
    x0, y0, _, _ = padded.box
    ref_px = (np.asarray(points, float) - [x0, y0] + 0.5) / padded.scale - 0.5
    z = sample_depth(pair.reference.depth, ref_px)
    world = back_project(ref_px, z, pair.reference_K, pair.reference.T_world_camera)
    view = pair.task.view(pair.physics)
    uv, z_now = project(world, pair.task.intrinsics(), view.T_world_camera)
    seen = sample_depth(view.depth, np.nan_to_num(uv, nan=-1.0))
    known = np.isfinite(uv).all(1) & (seen > 0) & (np.abs(seen - z_now) < surface_tol_m)
    return np.where(known[:, None], uv, np.nan)


def _grid(box: tuple[int, int, int, int], step: int = 3) -> np.ndarray:
    x0, y0, x1, y1 = box
    rows, cols = np.mgrid[y0 + 1 : y1 : step, x0 + 1 : x1 : step]
    return np.stack([cols.ravel(), rows.ravel()], 1).astype(np.float64)


def oracle_truth(pair: Pair, padded: PaddedReference) -> Callable:
    """``truth(image_a, image_b)`` for :class:`OracleMatcher`: every known true match of a
    grid over the padded reference's content in the current view."""
    grid = _grid(padded.box)

    def truth(image_a: np.ndarray, image_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        where = true_matches(pair, padded, grid)
        known = np.isfinite(where).all(1)
        return grid[known], where[known]

    return truth


def feature_matcher(kind: str, dino_weights: str, image_size: int, seed: int) -> Matcher | None:
    """The configured image-feature backend, built once per evaluation (None for ``oracle``,
    whose matcher needs each pair's truth: :func:`oracle_matcher`).

    ``dino_weights``: ``random`` (a tiny ViT/8 with seeded random weights, the baseline), a
    checkpoint of ours (:func:`~robossl_photobot.vit.load_checkpoint`: the ``last.ckpt`` of an
    ``experiment=photobot/dino`` run), or the official ViT-S/8 weights file. Renders are
    fed at their own height: upsampling a 96 px render to 224 px adds no detail and costs
    5x the time.
    """
    if kind == "oracle":
        return None
    if kind == "sift":
        return SiftMatcher()
    if dino_weights == "random":
        torch.manual_seed(seed)
        return DinoMatcher(build_vit("tiny"), load_size=image_size, random_state=seed)
    if _is_our_checkpoint(dino_weights):
        return DinoMatcher(load_checkpoint(dino_weights), load_size=image_size, random_state=seed)
    return DinoMatcher.from_dino_weights(dino_weights, random_state=seed)


def oracle_matcher(pair: Pair, padded: PaddedReference, outlier_rate: float, seed: int) -> Matcher:
    """True matches of ``pair`` with ``outlier_rate`` of them moved to random pixels."""
    return OracleMatcher(oracle_truth(pair, padded), outlier_rate, random_state=seed)


def _is_our_checkpoint(path: str) -> bool:
    """Whether ``path`` was written by :func:`~robossl_photobot.vit.save_checkpoint`: those
    carry a checksum file, the official weights do not (and are read as a state dict)."""
    file = Path(path).expanduser()
    if not file.is_file():
        raise ConfigError(f"dino_weights={path}: no such file (or `random` for random weights)")
    return checksum_path(file).is_file()


def scale_threshold(threshold_px: float, width: int, scale: bool) -> float:
    """A threshold stated for the dissertation's 640 px wide images, in this image's pixels
    when ``scale`` (``tau * width / 640``), else unchanged."""
    return threshold_px * width / 640 if scale else threshold_px


def run_adjustment(
    pair: Pair,
    matcher: Matcher | None,
    estimator,
    *,
    k: int,
    steps: int,
    outlier_rate: float,
    seed: int,
    patience: int | None = None,
) -> Adjustment:
    """An adjustment from the initial view, scored by the keypoint error; ``matcher`` None is
    the pair's oracle. ``patience`` None runs all ``steps`` (the curves of Figs 6.8/6.9)."""
    pair.restart()
    height, width = pair.home_view_shape
    padded = pad_reference(pair.reference.rgb, height, width)
    if matcher is None:
        matcher = oracle_matcher(pair, padded, outlier_rate, seed)
    return adjust_view(
        pair.task,
        pair.physics,
        pair.reference.rgb,
        matcher,
        estimator,
        k=k,
        max_steps=steps,
        patience=patience,
        truth=pair.keypoint_error,
        random_state=seed,
    )
