"""Reference/scene pairs of section 6.4.2 and their ground truth, shared by the evaluators.

A pair is the studio scene the robot is in (its camera starts at the arm's home pose: the
"reference suggestion only" view) and a reference photo: a render of the same preset from
another seed for a cross-scene pair (other instances, colours and layout jitter; with the
simulator's ``vary``, another room, table, lighting and clutter too) or the same seed for a
same-scene one. The reference comes from a camera of its own, whose intrinsics, aspect
ratio and resolution differ from the robot's (the dissertation's reference intrinsics are
unknown), at a reachable pose tens of centimetres and degrees from home. Both studios are
made by the run's simulator (:class:`~robossl.sim.SimulatorSpec`), the sizes set here.

Ground truth (evaluation only, the adjustment loop never reads it):

- the **keypoint error** of a view: the mean pixel distance between the labelled keypoints
  (object centres, the person's head and hands) in the padded reference and the same-named
  keypoints of the robot's scene in the view, over those inside the reference (clutter,
  which differs between seeds, is left out);
- the **true match** of a reference pixel: the same part of the same kind of thing in the
  robot's view (:mod:`~robossl_photobot.evaluators.semantic_truth`), on objects and the
  person only; it feeds the semantic oracle and scores the other matchers
  (:func:`~robossl_photobot.matchers.correct_share`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import cv2
import numpy as np
import torch
from annotated_types import Ge, Gt, Lt

from robossl.checkpoints import checksum_path
from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, PositiveInt, Probability
from robossl_photobot.adjust import Adjustment, adjust_view
from robossl_photobot.camera import project
from robossl_photobot.evaluators.semantic_truth import (
    ReferenceParts,
    decoy_matches,
    semantic_matches,
)
from robossl_photobot.matchers import DinoMatcher, Matcher, OracleMatcher, SiftMatcher
from robossl_photobot.pnp import PaddedReference, pad_reference
from robossl_photobot.studio import SceneName, View
from robossl_photobot.styles import Style, stylise
from robossl_photobot.vit import build_vit, load_checkpoint

__all__ = [
    "OBJECT_PRESETS",
    "PERSON_PRESETS",
    "Pair",
    "PairStudy",
    "feature_matcher",
    "make_pairs",
    "oracle_matcher",
    "run_adjustment",
    "scale_threshold",
    "true_matches",
]

#: the four object scenes of Fig 6.7 and the two with a person (section 6.4.2)
OBJECT_PRESETS = (
    "mug_and_book",
    "plate_and_utensils",
    "mug_and_book_distractors",
    "plate_and_utensils_distractors",
)
PERSON_PRESETS = ("human_and_cellphone", "confident_human")

#: pairs of studios tried per pair before a study gives up on finding a reference pose
SCENE_DRAWS = 4

#: what ``study.matcher`` names: the semantic oracle, SIFT, the DINO ViT path
MatcherName = Literal["oracle", "sift", "dino", "dense", "dense_privileged"]


@dataclass
class Pair:
    """One reference and the scene to photograph (see the module docstring)."""

    name: str
    preset: str
    env: object
    reference: View
    reference_K: np.ndarray
    reference_parts: ReferenceParts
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
        names = [
            n
            for n in self.reference_keypoints_px
            if n in self.keypoints and not n.startswith("clutter_")
        ]
        if not names:
            return float("nan")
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
    The studios come from the run's simulator (``simulator=photobot_studio``, whose
    ``fovy``, ``ik_samples`` and ``vary`` they keep); the sizes below replace its own.

    Attributes:
        num_pairs: reference/scene pairs, cycling through ``presets``.
        presets: the scenes (Fig 6.7's four object scenes and the two with a person).
        matcher: ``oracle`` (the semantic oracle: true object/person matches with
            ``oracle_noise_px`` noise and ``outlier_rate`` structured outliers), ``sift``,
            ``dino`` or ``dense`` (descriptors learned from the robot's own views,
            :mod:`robossl_photobot.dense`).
        outlier_rate, oracle_noise_px: the oracle's share of wrong matches and its
            localisation noise (standard deviation, px).
        dino_weights: ``random``, a checkpoint of ours, or the official ViT-S/8 file.
        dense_weights: ``shipped`` (the package's) or a ``photobot.dense`` checkpoint.
        cross_scene: reference from another seed of the preset (else the same scene).
        image_size, width: the robot camera's image.
        reference_size, reference_width, reference_fovy: the reference camera's image
            height, width and vertical field of view (degrees).
        reference_offset_m, reference_angle_deg: how far the reference pose is from home.
        reference_style: the reference's medium (:mod:`~robossl_photobot.styles`).
    """

    num_pairs: PositiveInt = 6
    presets: tuple[SceneName, ...] = (*OBJECT_PRESETS, *PERSON_PRESETS)
    matcher: MatcherName = "oracle"
    outlier_rate: Probability = 0.3
    oracle_noise_px: NonNegativeFloat = 1.0
    dino_weights: str = "random"
    dense_weights: str = "shipped"
    cross_scene: bool = True
    image_size: PositiveInt = 96
    width: PositiveInt = 128
    reference_size: PositiveInt = 120
    reference_width: PositiveInt = 90
    reference_fovy: Annotated[float, Gt(10), Lt(170)] = 48.0
    reference_offset_m: Annotated[float, Ge(0)] = 0.2
    reference_angle_deg: Annotated[float, Ge(0)] = 15.0
    reference_style: Style = "none"

    def pairs(self, ctx) -> list[Pair]:
        """This study's pairs from the run's simulator, drawn from the ``pairs`` stream."""
        from robossl.evaluation import rng

        if ctx.simulator is None:
            raise ConfigError(
                "the PhotoBot view-adjustment evaluators build their studios from the run's "
                "simulator; add `simulator=photobot_studio` (the photobot experiments do)."
            )
        seed = int(rng(ctx, "pairs").integers(2**31))
        return self.make(ctx.simulator, seed)

    def make(self, studio: Callable, seed: int) -> list[Pair]:
        """The pairs from ``studio`` (a simulator spec or ``make_studio``) and ``seed``."""
        return make_pairs(
            studio,
            self.num_pairs,
            seed,
            cross_scene=self.cross_scene,
            image_size=self.image_size,
            width=self.width,
            reference_size=self.reference_size,
            reference_width=self.reference_width,
            reference_fovy=self.reference_fovy,
            offset_m=self.reference_offset_m,
            angle_deg=self.reference_angle_deg,
            presets=list(self.presets),
            style=self.reference_style,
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
                noise_px=self.oracle_noise_px,
                seeds=seeds,
                advance=advance,
            )
        return pairs, curves, examples

    def check_weights(self, kinds: Sequence[str]) -> None:
        """Refuse, when the evaluator is built, weights that ``kinds`` would need and that are
        missing, rather than after the matchers before it have scored every pair."""
        if "dense" in kinds or "dense_privileged" in kinds:
            from robossl_photobot.dense.matcher import dense_weights_file

            dense_weights_file(self.dense_weights)

    def feature_matcher(self, seed: int, kind: str | None = None) -> Matcher | None:
        """The configured matcher, or ``kind``'s (None for the oracle, built per pair)."""
        return feature_matcher(
            kind or self.matcher, self.dino_weights, self.image_size, seed, self.dense_weights
        )

    def describe(self, count: int, repeats: int | None = None, matcher: str | None = None) -> str:
        """``semantic oracle matches (30% structured outliers, 1 px noise), 6 cross-scene ...``."""
        kind = matcher or self.matcher
        matches = f"{kind} matches"
        if kind == "oracle":
            matches = (
                f"semantic oracle matches ({self.outlier_rate:.0%} structured outliers, "
                f"{self.oracle_noise_px:g} px noise)"
            )
        elif kind == "each":
            matches = "each matcher"
        runs = f" x {repeats} repeats" if repeats is not None else ""
        scene = "cross" if self.cross_scene else "same"
        style = f", {self.reference_style} references" if self.reference_style != "none" else ""
        return (
            f"{matches}, {count} {scene}-scene pairs{runs}, robot {self.image_size} x "
            f"{self.width} px, reference {self.reference_size} x {self.reference_width} px at "
            f"{self.reference_fovy:g} deg{style}"
        )


def make_pairs(
    studio: Callable,
    num_pairs: int,
    seed: int,
    *,
    cross_scene: bool = True,
    image_size: int = 96,
    width: int = 128,
    reference_size: int = 120,
    reference_width: int = 90,
    reference_fovy: float | None = 48.0,
    offset_m: float = 0.2,
    angle_deg: float = 15.0,
    presets: Sequence[str] = (*OBJECT_PRESETS, *PERSON_PRESETS),
    style: Style = "none",
) -> list[Pair]:
    """``num_pairs`` pairs cycling through ``presets``; pair ``i`` uses seeds from ``seed``.

    ``studio(**kwargs)`` builds a studio (the run's simulator spec, or ``make_studio``);
    ``reference_fovy`` None gives the reference camera the robot's field of view. The
    reference pose is home moved by ``offset_m`` in a random direction and turned by
    ``angle_deg`` about a random axis; a draw the reference arm cannot reach, or from which
    fewer than two labelled keypoints are in the picture, is redrawn. A pair of studios where
    no draw succeeds (a varied room can put the table where the reference arm cannot see it)
    is replaced by the next studios of the same generator, up to ``SCENE_DRAWS`` times, so
    one unlucky room does not end the study; seeds where every first draw succeeds give the
    same pairs as without the retry.
    """
    gen = np.random.default_rng(seed)
    fovy = {} if reference_fovy is None else {"fovy": reference_fovy}
    pairs = []
    for i in range(num_pairs):
        preset = presets[i % len(presets)]
        for _ in range(SCENE_DRAWS):
            scene_seed = int(gen.integers(2**31))
            ref_seed = int(gen.integers(2**31)) if cross_scene else scene_seed
            env = studio(image_size=image_size, width=width, random_state=scene_seed, scene=preset)
            env.reset()
            ref_env = studio(
                image_size=reference_size,
                width=reference_width,
                random_state=ref_seed,
                scene=preset,
                **fovy,
            )
            ref_env.reset()
            home = env.task.camera_pose(env.physics)
            found = _reference_view(ref_env, home, gen, offset_m, angle_deg)
            if found is not None:
                break
            env.close()  # a studio pair given up on holds renderers nothing else frees
            ref_env.close()
        else:
            raise ConfigError(
                f"pair {i} ({preset}): no reachable reference pose within {offset_m} m / "
                f"{angle_deg} deg of home that sees two labelled keypoints, in {SCENE_DRAWS} "
                "pairs of studios; lower study.reference_offset_m or study.reference_angle_deg"
            )
        reference, ref_px = found
        parts = ReferenceParts.of(ref_env.task, ref_env.physics)
        if style != "none":
            reference = View(
                stylise(reference.rgb, style),
                reference.depth,
                reference.segmentation,
                reference.names,
                reference.T_world_camera,
            )
        pairs.append(
            Pair(
                f"{preset}/{scene_seed}{'x' + str(ref_seed) if cross_scene else ''}",
                preset,
                env,
                reference,
                ref_env.task.intrinsics(),
                parts,
                ref_px,
                env.task.keypoints(env.physics),
                home,
            )
        )
    return pairs


def _reference_view(ref_env, home, gen, offset_m: float, angle_deg: float, draws: int = 32):
    """A reachable reference pose near ``home`` with two or more keypoints in view, as
    ``(view, keypoint pixels)``; None when none of ``draws`` draws is one."""
    task, physics = ref_env.task, ref_env.physics
    K = task.intrinsics()
    for _ in range(draws):
        direction = gen.normal(size=3)
        axis = gen.normal(size=3)
        pose = home.copy()
        pose[:3, 3] += offset_m * direction / np.linalg.norm(direction)
        rotation = cv2.Rodrigues(np.deg2rad(angle_deg) * axis / np.linalg.norm(axis))[0]
        pose[:3, :3] = home[:3, :3] @ rotation
        if not task.move_camera(physics, pose).reached:
            continue
        view = task.view(physics)
        points = {n: p for n, p in task.keypoints(physics).items() if not n.startswith("clutter_")}
        names = list(points)
        uv, z = project(np.array([points[n] for n in names]), K, view.T_world_camera)
        h, w = view.rgb.shape[:2]
        inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        if inside.sum() >= 2:
            return view, {n: uv[j] for j, n in enumerate(names) if inside[j]}
    return None


def _reference_pixels(padded: PaddedReference, points: np.ndarray) -> np.ndarray:
    """Padded-reference pixels ``(n, 2)`` -> pixels of the reference image itself."""
    x0, y0, _, _ = padded.box
    return (np.asarray(points, float) - [x0, y0] + 0.5) / padded.scale - 0.5


def true_matches(pair: Pair, padded: PaddedReference, points: np.ndarray) -> np.ndarray:
    """Where padded-reference pixels ``(n, 2)`` truly are in the robot's current view.

    NaN where unknown: off the reference, off an object or the person, or that part not
    seen by the robot's camera
    (:func:`~robossl_photobot.evaluators.semantic_truth.semantic_matches`).
    """
    return semantic_matches(
        pair.reference,
        pair.reference_K,
        pair.reference_parts,
        _reference_pixels(padded, points),
        pair.task,
        pair.physics,
        pair.task.view(pair.physics),
        pair.task.geom_ids(pair.physics),
    )


def _grid(box: tuple[int, int, int, int], step: int = 3) -> np.ndarray:
    x0, y0, x1, y1 = box
    rows, cols = np.mgrid[y0 + 1 : y1 : step, x0 + 1 : x1 : step]
    return np.stack([cols.ravel(), rows.ravel()], 1).astype(np.float64)


def oracle_truth(pair: Pair, padded: PaddedReference) -> Callable:
    """``truth(image_a, image_b)`` for :class:`OracleMatcher`: every known true match of a
    grid over the padded reference's content in the current view (objects and person only)."""
    grid = _grid(padded.box)

    def truth(image_a: np.ndarray, image_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        where = true_matches(pair, padded, grid)
        known = np.isfinite(where).all(1)
        return grid[known], where[known]

    return truth


def oracle_decoys(pair: Pair, padded: PaddedReference, seed: int) -> Callable:
    """``decoys(points_a)`` for :class:`OracleMatcher`: the structured outliers of
    :func:`~robossl_photobot.evaluators.semantic_truth.decoy_matches` in the current view."""
    gen = np.random.default_rng(seed)

    def decoys(points: np.ndarray) -> np.ndarray:
        return decoy_matches(
            pair.reference,
            pair.reference_K,
            pair.reference_parts,
            _reference_pixels(padded, points),
            pair.task,
            pair.physics,
            pair.task.view(pair.physics),
            pair.task.geom_ids(pair.physics),
            gen,
        )

    return decoys


def oracle_matcher(
    pair: Pair, padded: PaddedReference, outlier_rate: float, seed: int, noise_px: float = 0.0
) -> Matcher:
    """The semantic oracle of ``pair``: true object/person matches with ``noise_px``
    localisation noise, ``outlier_rate`` of them moved onto the wrong part (a same-class
    copy, the other limb, another object) or, where none is in view, a random pixel."""
    return OracleMatcher(
        oracle_truth(pair, padded),
        outlier_rate,
        random_state=seed,
        noise_px=noise_px,
        decoys=oracle_decoys(pair, padded, seed),
    )


def feature_matcher(
    kind: str, dino_weights: str, image_size: int, seed: int, dense_weights: str = "shipped"
) -> Matcher | None:
    """The configured image-feature backend, built once per evaluation (None for ``oracle``,
    whose matcher needs each pair's truth: :func:`oracle_matcher`).

    ``dino_weights``: ``random`` (a tiny ViT/8 with seeded random weights, the baseline), a
    checkpoint of ours (:func:`~robossl_photobot.vit.load_checkpoint`: the ``last.ckpt`` of an
    ``experiment=photobot/dino`` run), or the official ViT-S/8 weights file. Renders are
    fed at their own height: upsampling a 96 px render to 224 px adds no detail and costs
    5x the time.

    ``dense_weights``: ``shipped`` or a ``photobot.dense`` checkpoint
    (:func:`~robossl_photobot.dense.matcher.dense_matcher`): self-supervised ones for
    ``dense``, ones trained with privileged cross-instance pairs for ``dense_privileged``.
    """
    if kind == "oracle":
        return None
    if kind == "sift":
        return SiftMatcher()
    if kind in ("dense", "dense_privileged"):
        from robossl_photobot.dense.matcher import dense_matcher

        privileged = kind == "dense_privileged"
        return dense_matcher(dense_weights, privileged, random_state=seed)
    if dino_weights == "random":
        torch.manual_seed(seed)
        return DinoMatcher(build_vit("tiny"), load_size=image_size, random_state=seed)
    if _is_our_checkpoint(dino_weights):
        return DinoMatcher(load_checkpoint(dino_weights), load_size=image_size, random_state=seed)
    return DinoMatcher.from_dino_weights(dino_weights, random_state=seed)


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
    noise_px: float = 0.0,
) -> Adjustment:
    """An adjustment from the initial view, scored by the keypoint error; ``matcher`` None is
    the pair's semantic oracle (``outlier_rate``, ``noise_px``). ``patience`` None runs all
    ``steps`` (the curves of Figs 6.8/6.9)."""
    pair.restart()
    height, width = pair.home_view_shape
    padded = pad_reference(pair.reference.rgb, height, width)
    if matcher is None:
        matcher = oracle_matcher(pair, padded, outlier_rate, seed, noise_px)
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
