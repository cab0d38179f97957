"""Finger-pad tactile images and contact areas from MuJoCo's contacts (Figs 5.4, 5.5).

Each finger pad is a box whose inner face is the sensing surface. A reading takes every
contact between a pad and an object whose normal force is above a threshold, expresses its
point in the pad's frame and keeps its two in-face coordinates (``x`` across the finger,
``z`` along the approach axis, positive towards the fingertip). The contact area is the
area of those points' convex hull: with ``multiccd`` a flat patch contributes the corners of
the overlap polygon, so the hull is the patch (a shallow grasp on a plate's rim touches a
sliver, a deep one a full pad). The image is a ``G x G`` taxel grid over the face, each
taxel inside the hull carrying an equal share of the pad's normal force, the picture of
Fig 5.4 (the Finger-STS's contact region), at a taxel pitch of ``face / G``.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = ["TactileReading", "TactileSensor"]


@dataclasses.dataclass(frozen=True)
class TactileReading:
    """One reading of both finger pads.

    Attributes:
        images: ``(2, G, G)`` float32, normal force per taxel (N); row = ``z`` (approach
            axis, fingertip last), column = ``x``.
        areas: ``(2,)`` contact area per pad (m^2), the convex hull of its contact points.
        forces: ``(2,)`` total normal force per pad (N).
        centroids: ``(2, 2)`` contact centroid ``(x, z)`` in each pad's frame (m); NaN
            without contact. ``z > 0``: the contact sits towards the fingertip (shallow).
        pad_area: the sensing face's area (m^2), so ``areas / pad_area`` is the coverage.
    """

    images: np.ndarray
    areas: np.ndarray
    forces: np.ndarray
    centroids: np.ndarray
    pad_area: float

    @property
    def contact_area(self) -> float:
        """The smaller pad's contact area (m^2): a grasp is as stable as its weaker side."""
        return float(self.areas.min())

    @property
    def coverage(self) -> float:
        """:attr:`contact_area` as a fraction of the pad face."""
        return self.contact_area / self.pad_area


class TactileSensor:
    """Reads :class:`TactileReading` from the contacts of two pad geoms with object geoms."""

    def __init__(self, grid: int = 16, threshold: float = 0.05):
        self.grid, self.threshold = grid, threshold

    def after_compile(self, physics, pad_ids: np.ndarray, object_geom_ids) -> None:
        """Resolve the pads and the objects' geoms, and lay the taxel grid over the faces."""
        self._pads = [int(i) for i in pad_ids]
        self._objects = np.zeros(physics.model.ngeom, dtype=bool)
        self._objects[list(object_geom_ids)] = True
        half = physics.model.geom_size[self._pads[0]]
        self._half = np.array([half[0], half[2]])  # the face spans the pad's x and z
        edges = [np.linspace(-h, h, self.grid + 1) for h in self._half]
        centres = [(e[:-1] + e[1:]) / 2 for e in edges]
        zz, xx = np.meshgrid(centres[1], centres[0], indexing="ij")
        self._taxels = np.stack([xx.ravel(), zz.ravel()], axis=1)
        self._pad_area = float(4 * self._half.prod())

    def read(self, physics) -> TactileReading:
        """The reading of the current state, with contact forces solved for that state.

        ``physics.step()`` (dm_control's legacy step) ends with ``mj_step1``: the contacts
        are detected at the new positions but the constraint forces are the previous
        step's, laid out for the previous contact list. Whenever the set of pad contacts
        changes from one step to the next (a pad on an edge or across two faces, where
        the box-box collider alternates between 8 and 12 points) that mismatch read 0 N
        on a pad that held a cup at 13 N with the fingers still to 0.01 mm, so a held
        object counted as dropped and a grasp as empty (measured, plugins/pvp/docs/results.md).
        ``mj_forward`` solves the constraints for the current contacts; the next step
        recomputes everything it writes, so reading changes no trajectory.
        """
        mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
        points = [self._pad_points(physics, pad) for pad in self._pads]
        images = np.zeros((2, self.grid, self.grid), np.float32)
        areas, forces, centroids = np.zeros(2), np.zeros(2), np.full((2, 2), np.nan)
        for k, (xz, normal) in enumerate(points):
            if not len(xz):
                continue
            forces[k] = normal.sum()
            centroids[k] = np.average(xz, axis=0, weights=normal)
            hull = _hull(xz)
            areas[k] = 0.0 if hull is None else hull.volume
            images[k] = self._image(xz, hull, forces[k])
        return TactileReading(images, areas, forces, centroids, self._pad_area)

    def _pad_points(self, physics, pad: int) -> tuple[np.ndarray, np.ndarray]:
        """In-face ``(x, z)`` and normal force of the pad's object contacts above threshold."""
        model, data = physics.model.ptr, physics.data.ptr
        rotation = data.geom_xmat[pad].reshape(3, 3)
        origin = data.geom_xpos[pad]
        force = np.zeros(6)
        xz, normal = [], []
        for i in range(data.ncon):
            contact = data.contact[i]
            other = contact.geom2 if contact.geom1 == pad else contact.geom1
            if pad not in (contact.geom1, contact.geom2) or not self._objects[other]:
                continue
            mujoco.mj_contactForce(model, data, i, force)
            if force[0] < self.threshold:
                continue
            local = rotation.T @ (contact.pos - origin)
            xz.append(local[[0, 2]])
            normal.append(force[0])
        return np.reshape(xz, (-1, 2)), np.asarray(normal)

    def _image(self, xz: np.ndarray, hull, total: float) -> np.ndarray:
        """Taxels inside the hull (or under the points, for a line or point contact)."""
        if hull is not None:
            equations = hull.equations
            inside = np.all(self._taxels @ equations[:, :2].T + equations[:, 2] <= 1e-9, axis=1)
        else:
            inside = np.zeros(len(self._taxels), dtype=bool)
        pitch = 2 * self._half / self.grid
        index = np.clip(((xz + self._half) / pitch).astype(int), 0, self.grid - 1)
        flat = inside.reshape(self.grid, self.grid)
        flat[index[:, 1], index[:, 0]] = True
        image = np.zeros((self.grid, self.grid), np.float32)
        image[flat] = total / flat.sum()
        return image


def _hull(xz: np.ndarray):
    """The 2-D convex hull of the points, or None when they span no area."""
    if len(xz) < 3:
        return None
    try:
        return ConvexHull(xz)
    except QhullError:
        return None
