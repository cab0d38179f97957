"""Where a reference photo's subject truly is in the robot's view: the semantic oracle's truth.

Two seeds of a preset hold different instances of the same kinds of things (another mug,
another person's pose) in a different room, so a true match cannot be "the same world
point": it is the *same part of the same kind of thing*. A reference pixel on a subject
(a catalogue object or a body of the person, :meth:`~robossl_photobot.studio.Studio.subject_parts`)
is expressed in that part's frame, divided by the part's size, and carried to the same-named
part of the robot's scene (``mug_0`` to ``mug_0``, ``person/torso`` to ``person/torso``)
times that part's size; it is a true match where the robot's camera sees that part there.
Pixels on the room, the table, the stool or the arm have no truth (NaN): the oracle never
matches them, and they are not scored.

:func:`decoy_matches` carries the same points to the wrong part instead: another instance
of the class (the distractor mug), the other hand, or another object, the structured
outliers semantic features make.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robossl_photobot.camera import back_project, project, sample_depth
from robossl_photobot.studio import Part

__all__ = ["ReferenceParts", "decoy_matches", "semantic_matches"]

#: how far (m) the carried point may lie from the surface the robot's camera sees there
SURFACE_TOL_M = 0.05


@dataclass(frozen=True)
class ReferenceParts:
    """The reference photo's ground truth for semantic transfer (evaluation only).

    Attributes:
        geoms: ``(h, w)`` geom id per reference pixel (-1 for none).
        parts: geom id -> :class:`~robossl_photobot.studio.Part` of the reference scene.
        frames: body id -> ``(position (3,), rotation (3, 3))`` in the reference's world.
    """

    geoms: np.ndarray
    parts: dict[int, Part]
    frames: dict[int, tuple[np.ndarray, np.ndarray]]

    @staticmethod
    def of(task, physics) -> ReferenceParts:
        """Render the geom ids of ``task``'s camera now and record its parts' frames."""
        parts = task.subject_parts()
        return ReferenceParts(task.geom_ids(physics), parts, body_frames(physics, parts))


def body_frames(physics, parts: dict[int, Part]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """body id -> its world position and rotation, for the bodies of ``parts``."""
    bodies = {p.body for p in parts.values()}
    return {
        b: (physics.data.xpos[b].copy(), physics.data.xmat[b].reshape(3, 3).copy()) for b in bodies
    }


def _local_points(reference, K_ref, ref: ReferenceParts, ref_px: np.ndarray):
    """``(keys, local (n, 3) / size, categories)`` of reference pixels; key None off subjects."""
    h, w = ref.geoms.shape
    cols = np.clip(np.round(ref_px[:, 0]).astype(int), 0, w - 1)
    rows = np.clip(np.round(ref_px[:, 1]).astype(int), 0, h - 1)
    inside = np.isfinite(ref_px).all(1) & (ref_px[:, 0] > -0.5) & (ref_px[:, 1] > -0.5)
    inside &= (ref_px[:, 0] < w - 0.5) & (ref_px[:, 1] < h - 0.5)
    z = sample_depth(reference.depth, np.nan_to_num(ref_px, nan=-1.0))
    world = back_project(np.nan_to_num(ref_px), z, K_ref, reference.T_world_camera)
    keys, local, categories = [], np.full((len(ref_px), 3), np.nan), []
    for i, (r, c) in enumerate(zip(rows, cols, strict=True)):
        part = ref.parts.get(int(ref.geoms[r, c])) if inside[i] and z[i] > 0 else None
        keys.append(None if part is None else part.key)
        categories.append(None if part is None else part.category)
        if part is not None:
            position, rotation = ref.frames[part.body]
            local[i] = rotation.T @ (world[i] - position) / part.size
    return keys, local, categories


def _carry(local, targets: list[Part | None], task, physics, view, geoms) -> np.ndarray:
    """Pixels of the robot's view where ``local`` points on ``targets`` are seen; NaN else."""
    parts = task.subject_parts()
    frames = body_frames(physics, parts)
    out = np.full((len(local), 2), np.nan)
    world = np.full((len(local), 3), np.nan)
    for i, target in enumerate(targets):
        if target is not None and np.isfinite(local[i]).all():
            position, rotation = frames[target.body]
            world[i] = rotation @ (local[i] * target.size) + position
    known = np.isfinite(world).all(1)
    if not known.any():
        return out
    uv, z = project(world[known], task.intrinsics(), view.T_world_camera)
    h, w = geoms.shape
    seen = sample_depth(view.depth, np.nan_to_num(uv, nan=-1.0))
    for j, i in enumerate(np.flatnonzero(known)):
        u, v = uv[j]
        if not (np.isfinite(u) and z[j] > 0 and -0.5 < u < w - 0.5 and -0.5 < v < h - 0.5):
            continue
        there = parts.get(int(geoms[int(round(v)), int(round(u))]))
        same = there is not None and (
            there.key == targets[i].key or there.category == targets[i].category == "person"
        )
        if same and abs(seen[j] - z[j]) < SURFACE_TOL_M:
            out[i] = uv[j]
    return out


def _by_key(task) -> dict[str, Part]:
    return {p.key: p for p in task.subject_parts().values()}


def semantic_matches(
    reference, K_ref, ref: ReferenceParts, ref_px: np.ndarray, task, physics, view, geoms
) -> np.ndarray:
    """Where reference pixels ``(n, 2)`` (reference image pixels) truly are in ``view``.

    NaN where unknown: off a subject, without reference depth, a part the robot's scene
    lacks, outside the view, or hidden there (see the module docstring).
    """
    ref_px = np.asarray(ref_px, float).reshape(-1, 2)
    keys, local, _ = _local_points(reference, K_ref, ref, ref_px)
    here = _by_key(task)
    targets = [None if k is None else here.get(k) for k in keys]
    return _carry(local, targets, task, physics, view, geoms)


def _decoy_target(key: str, category: str, here: dict[str, Part], rng) -> Part | None:
    """The wrong part a semantic matcher would confuse ``key`` with (see the module doc)."""
    if category == "person":
        swapped = key.replace("left", "\0").replace("right", "left").replace("\0", "right")
        return here.get(swapped) if swapped != key else None
    same_class = [p for p in here.values() if p.category == category and p.key != key]
    others = [p for p in here.values() if p.category not in (category, "person")]
    pool = same_class or others
    return pool[rng.integers(len(pool))] if pool else None


def decoy_matches(
    reference, K_ref, ref: ReferenceParts, ref_px: np.ndarray, task, physics, view, geoms, rng
) -> np.ndarray:
    """Structured outliers: reference pixels carried onto the *wrong* part of the robot's
    scene (a same-class copy, the other limb, another object); NaN where no wrong part is
    in view, so the caller can fall back to a random pixel."""
    ref_px = np.asarray(ref_px, float).reshape(-1, 2)
    keys, local, categories = _local_points(reference, K_ref, ref, ref_px)
    here = _by_key(task)
    targets = [
        None if k is None else _decoy_target(k, c, here, rng)
        for k, c in zip(keys, categories, strict=True)
    ]
    return _carry(local, targets, task, physics, view, geoms)
