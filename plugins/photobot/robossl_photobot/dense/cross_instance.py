"""Cross-instance pairs for the dense descriptors: **privileged supervision** from the simulator.

Within one scene, depth and the arm's poses say which pixels match (:mod:`.pairs`); across two
scenes nothing the robot senses does. Evaluation pairs are across scenes (another mug, another
person's pose, another room), so this variant, named as privileged wherever it is used, takes
the truth the semantic oracle is built on
(:func:`~robossl_photobot.evaluators.semantic_truth.semantic_matches`): a pixel on a part of
scene A's subject matches the same place on the same-named part of scene B, where B's camera
sees it. It also gives each view its *subject mask* (objects and the person; not the room,
table, stool or arm), which trains the saliency head the matcher keeps its matches on, the
role the CLS attention has for the DINO path.

Both scenes of a pair are built from one random catalogue spec (never a Fig 6.7 preset): the
same kinds of things, each scene drawing its own instances, colours, layout, room, table,
lighting and clutter (``vary``), and the person its own pose parameters.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robossl_photobot.dense.views import SceneViews, near_pose

__all__ = ["CrossInstanceViews", "render_cross_instance"]


@dataclass(frozen=True)
class CrossInstanceViews:
    """Views of ``P`` scene pairs and their true matches.

    Attributes:
        a, b: the two scenes' :class:`~.views.SceneViews` (``S = P``).
        masks: ``(P, 2, V, H, W)`` bool subject masks of each view (scene a, then b).
        match_a, match_b: ``(P, V, V, M)`` int32 row-major pixel indices of matches between
            view i of a and view j of b, -1 past the pair's count.
    """

    a: SceneViews
    b: SceneViews
    masks: np.ndarray
    match_a: np.ndarray
    match_b: np.ndarray

    @classmethod
    def load(cls, path: Path) -> CrossInstanceViews:
        with np.load(path) as data:
            a = SceneViews(data["rgb_a"], data["depth_a"], data["poses_a"], data["K"])
            b = SceneViews(data["rgb_b"], data["depth_b"], data["poses_b"], data["K"])
            return cls(a, b, data["masks"], data["match_a"], data["match_b"])

    def save(self, path: Path) -> None:
        a, b = self.a, self.b
        np.savez(
            path,
            rgb_a=a.rgb,
            depth_a=a.depth,
            poses_a=a.poses,
            rgb_b=b.rgb,
            depth_b=b.depth,
            poses_b=b.poses,
            K=a.K,
            masks=self.masks,
            match_a=self.match_a,
            match_b=self.match_b,
        )


def _another_instance(spec, rs: np.random.RandomState):
    """``spec`` with the person's pose drawn again (objects are redrawn by the studio)."""
    if not spec.person:
        return spec
    from robossl_photobot.entities import ARCHETYPES, PARAMETERS

    names = sorted(ARCHETYPES[spec.emotion])
    parameters = {k: float(rs.uniform(lo, hi)) for k, (lo, hi) in PARAMETERS.items()}
    return dataclasses.replace(spec, archetype=names[rs.randint(len(names))], parameters=parameters)


def _scene_views(env, gen, views_per_scene: int, offset_m: float, angle_deg: float):
    """The views of one studio from ``views_per_scene`` arm poses, with the geom ids of each."""
    task, physics = env.task, env.physics
    home = task.camera_pose(physics)
    views, geoms = [], []
    for index in range(views_per_scene):
        if index:
            task.move_camera(physics, near_pose(home, gen, offset_m, angle_deg))
        views.append(task.view(physics))
        geoms.append(task.geom_ids(physics))
    return views, geoms


def _true_matches(ref_view, ref_parts, task_b, physics_b, view_b, geoms_b, K, gen, count):
    """Up to ``count`` ``(a, b)`` pixel-index pairs: subject pixels of ``ref_view`` and where
    the same place on the same part lies in ``view_b``. Clutter is left out: its parts'
    names (``clutter_0``) do not say what they are, so they carry to nothing true."""
    from robossl_photobot.evaluators.semantic_truth import semantic_matches

    width = ref_parts.geoms.shape[1]
    named = {g: part for g, part in ref_parts.parts.items() if not part.key.startswith("clutter_")}
    on_subject = np.flatnonzero(_mask(ref_parts.geoms, named).ravel())
    if len(on_subject) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    drawn = gen.choice(on_subject, size=min(len(on_subject), 2 * count), replace=False)
    pixels = np.stack([drawn % width, drawn // width], 1).astype(np.float64)
    where = semantic_matches(ref_view, K, ref_parts, pixels, task_b, physics_b, view_b, geoms_b)
    known = np.isfinite(where).all(1)
    uv = np.rint(where[known]).astype(np.int64)  # inside the view: semantic_matches checks
    return drawn[known][:count], (uv[:, 1] * width + uv[:, 0])[:count]


def _mask(geoms: np.ndarray, parts: dict) -> np.ndarray:
    """Pixels on one of ``parts`` (geom id -> part): for the subject mask, every object,
    clutter included, and the person."""
    return np.isin(geoms, np.fromiter(parts, np.int64, len(parts)))


def render_cross_instance(
    num_pairs: int,
    views_per_scene: int,
    seed: int,
    image_size: int = 96,
    width: int = 128,
    offset_m: float = 0.15,
    angle_deg: float = 15.0,
    matches: int = 1024,
    ik_samples: int = 8,
) -> CrossInstanceViews:
    """Render ``num_pairs`` pairs of scenes of one random spec and their true matches."""
    from robossl_photobot.entities import sample_scene
    from robossl_photobot.evaluators.semantic_truth import ReferenceParts, body_frames
    from robossl_photobot.studio import Studio, StudioEnvironment

    gen = np.random.default_rng(seed)
    scenes_a, scenes_b, masks, match_a, match_b = [], [], [], [], []
    for _ in range(num_pairs):
        spec = sample_scene(np.random.RandomState(int(gen.integers(2**31))))
        envs = []
        for side in "ab":
            rs = np.random.RandomState(int(gen.integers(2**31)))
            task = Studio(
                image_size,
                width,
                random_state=rs,
                spec=spec if side == "a" else _another_instance(spec, rs),
                ik_samples=ik_samples,
                vary=True,
            )
            env = StudioEnvironment(task, random_state=rs)
            env.reset()
            envs.append(env)
        (views_a, geoms_a), (views_b, geoms_b) = (
            _scene_views(env, gen, views_per_scene, offset_m, angle_deg) for env in envs
        )
        task_a, task_b = envs[0].task, envs[1].task
        parts_a = task_a.subject_parts()
        frames_a = body_frames(envs[0].physics, parts_a)
        K = task_a.intrinsics()
        pair_a = np.full((views_per_scene, views_per_scene, matches), -1, np.int32)
        pair_b = pair_a.copy()
        for i, view in enumerate(views_a):
            reference = ReferenceParts(geoms_a[i], parts_a, frames_a)
            for j, view_b in enumerate(views_b):
                found_a, found_b = _true_matches(
                    view, reference, task_b, envs[1].physics, view_b, geoms_b[j], K, gen, matches
                )
                pair_a[i, j, : len(found_a)] = found_a
                pair_b[i, j, : len(found_b)] = found_b
        parts_b = task_b.subject_parts()
        masks.append([[_mask(g, parts_a) for g in geoms_a], [_mask(g, parts_b) for g in geoms_b]])
        match_a.append(pair_a)
        match_b.append(pair_b)
        scenes_a.append(views_a)
        scenes_b.append(views_b)
        for env in envs:
            env.close()

    def stack(views_per_pair) -> SceneViews:
        return SceneViews(
            np.asarray([[v.rgb for v in vs] for vs in views_per_pair], np.uint8),
            np.asarray([[v.depth for v in vs] for vs in views_per_pair], np.float32),
            np.asarray([[v.T_world_camera for v in vs] for vs in views_per_pair]),
            K,
        )

    return CrossInstanceViews(
        stack(scenes_a),
        stack(scenes_b),
        np.asarray(masks, bool),
        np.asarray(match_a),
        np.asarray(match_b),
    )
