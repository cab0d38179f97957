"""Grasp planning (section 5.3.1 "Grasp Planning"): antipodal grasps on the target objects.

The dissertation runs Grounding-DINO + SAM to find the objects a text names and
Contact-GraspNet to propose grasps on them. In simulation the scene knows its objects: the
task resolves the text through its objects' names, kinds and colours
(``task.resolve_target``: ``"blue plate"``, ``"plates"``, ``"cup"``, ``"objects"``; an
unknown target is a ConfigError listing them) and grasps are sampled on each object's mesh,
the classic antipodal way: a surface point, a ray along its inward normal to the opposite
contact, a finger opening within the gripper's bounds, and both contact normals inside the
friction cone of the contact axis. One more filter is physical: gravity's moment about the
contact axis must be small, since a two-pad grasp resists turning about that axis only by
the pads' torsional friction (measured here: a plate held 2-6 cm beside its centre of mass
pivots 4-7 cm in the hand during a retrieval). And the last is the pads' fit: each flat pad
must lie on the surface across its width (:meth:`AntipodalPlanner.pad_support`). A pad
pressed on an edge or a convex corner touches a line, which the tactile check reads as no
area, and tactile regrasping can only move the grasp along the approach axis, so it cannot
repair it (measured on the table setting's first, box-built bowl and cup walls: 69-85 % of
their grasps put a pad across a seam of the wall, plugins/pvp/docs/results.md). Anything with
:class:`GraspPlanner`'s ``plan`` can replace the sampler (a learned planner on the scene's
RGB-D render, ``task.scene_rgbd``).

Gripper frame convention (the Panda's grip site): ``z`` is the approach direction (from the
palm towards the object), ``x`` the axis along which the fingers close, origin midway
between the finger pads. The approach is the world's downward direction projected
orthogonal to the contact axis: from above, which for plates standing in a rack is also the
one direction the rack leaves free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

__all__ = ["AntipodalPlanner", "Grasp", "GraspPlanner", "PointCloudPlanner", "with_pose_error"]

DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class Grasp:
    """A parallel-jaw grasp: grip-site pose in the world, finger opening, quality.

    Attributes:
        pose: ``(4, 4)`` world pose of the grip site (z approach, x closing axis).
        width: distance between the two contacts, metres.
        score: in [0, 1]; 1 when both contact normals lie on the contact axis.
        target: name of the object grasped.
        depth: how far the object reaches from the grip site towards the palm (metres);
            small values are shallow grasps, the case tactile regrasping corrects.
        segment: for a grasp planned on the camera's view, the simulator's name of the
            segment it was planned on (the segmentation stand-in's identity, to score the
            cycle, never to decide); None for a grasp planned on the simulator's meshes.
    """

    pose: np.ndarray
    width: float
    score: float
    target: str
    depth: float
    segment: str | None = None

    @property
    def scored_object(self) -> str:
        """The simulator's name of the object this grasp is on (to score, not to decide)."""
        return self.segment or self.target


class GraspPlanner(Protocol):
    """What the collection cycle needs from a grasp planner."""

    def plan(self, task: Any, physics: Any, target: str, random_state: Any) -> list[Grasp]:
        """Candidate grasps on the objects ``target`` names, best first (may be empty)."""
        ...


def with_pose_error(
    grasps: list[Grasp], sigma_t: float, sigma_deg: float, rng: np.random.Generator
) -> list[Grasp]:
    """The grasps as a perception pipeline would report them: each pose off by its own error.

    The sampler plans on exact meshes and poses, so its grasps close centred on the object;
    the dissertation's grasps come from Contact-GraspNet on a camera's point cloud and carry
    the errors of calibration, depth noise and the network (section 5.3.1 lists them),
    which is what lets a stiff close push a plate against its rack. Each grasp's pose is
    right-multiplied by a random transform: a translation ``N(0, sigma_t^2 I)`` (metres) and
    a rotation vector ``N(0, sigma_deg^2 I)`` (degrees), both in the grasp frame (isotropic,
    so the frame does not change their distribution). ``depth`` stays what was planned: the
    robot does not know its error. No error (both 0) returns the grasps unchanged and draws
    nothing.
    """
    if sigma_t == 0 and sigma_deg == 0:
        return list(grasps)
    out = []
    for grasp in grasps:
        error = np.eye(4)
        error[:3, 3] = rng.normal(0.0, sigma_t, 3)
        error[:3, :3] = Rotation.from_rotvec(np.radians(rng.normal(0.0, sigma_deg, 3))).as_matrix()
        out.append(replace(grasp, pose=grasp.pose @ error))
    return out


@dataclass
class AntipodalPlanner:
    """Antipodal grasps sampled on the trimesh meshes of the target objects.

    Args:
        num_samples: surface points drawn per object.
        friction: Coulomb coefficient; the cone's half-angle is ``atan(friction)``.
        min_width, max_width: finger opening bounds (the Panda opens to 8 cm).
        max_depth: how far an object may reach past the grip site towards the palm before
            the palm would hit it (the Panda's pads span ~4 cm).
        max_axis_tilt: contact axes steeper than this (degrees from horizontal) are
            dropped: their approach from above would be nearly along the fingers.
        max_moment_arm: largest horizontal distance (metres) of the object's centre of
            mass from the contact axis, i.e. gravity's moment about it per unit weight.
        pad_width, pad_length: the finger pad's face across the finger and along the
            approach (the Panda's pads: 16 x 16 mm).
        pad_centre: where the pad's centre sits along the approach axis from the grip site
            (negative: towards the palm; the Panda's is 3.6 mm behind it).
        contact_tolerance: how far (metres) the surface may fall away from the pad's plane
            and still touch it: the contacts' compliance, 0.1-0.3 mm deep here (measured).
        min_pad_support: the share of the pad's width the surface must touch on both pads
            (:meth:`pad_support`); 0 keeps every grasp.
    """

    num_samples: int = 256
    friction: float = 0.5
    min_width: float = 0.002
    max_width: float = 0.075
    max_depth: float = 0.03
    max_axis_tilt: float = 60.0
    max_moment_arm: float = 0.015
    pad_width: float = 0.016
    pad_length: float = 0.016
    pad_centre: float = -0.0036
    contact_tolerance: float = 0.0005
    min_pad_support: float = 0.5

    def plan(self, task: Any, physics: Any, target: str, random_state: Any) -> list[Grasp]:
        """Grasps on the objects ``target`` names, in the world, best score first."""
        rng = np.random.default_rng(random_state)
        objects = {o.name: o for o in task.objects}
        grasps: list[Grasp] = []
        for name in task.resolve_target(target):
            pose = task.object_pose(physics, name)
            grasps += self.grasps_on_mesh(objects[name].mesh, pose, name, rng)
        return sorted(grasps, key=lambda g: -g.score)

    def grasps_on_mesh(
        self, mesh: trimesh.Trimesh, pose: np.ndarray, name: str, rng: np.random.Generator
    ) -> list[Grasp]:
        """Antipodal grasps on ``mesh`` (object frame) placed at ``pose`` in the world."""
        world = mesh.copy()
        world.apply_transform(pose)
        seed = int(rng.integers(2**31))
        points, faces = trimesh.sample.sample_surface(world, self.num_samples, seed=seed)
        normals = world.face_normals[faces]
        hits, rays, tris = world.ray.intersects_location(
            points - 1e-5 * normals, -normals, multiple_hits=False
        )
        cos_cone = math.cos(math.atan(self.friction))
        com = world.center_mass
        out = []
        for hit, ray, tri in zip(hits, rays, tris, strict=True):
            p, n_p, n_q = points[ray], normals[ray], world.face_normals[tri]
            axis = hit - p
            width = float(np.linalg.norm(axis))
            if not self.min_width <= width <= self.max_width:
                continue
            axis /= width
            if abs(axis @ np.cross(com - (p + hit) / 2, DOWN)) > self.max_moment_arm:
                continue
            cos_p, cos_q = float(-n_p @ axis), float(n_q @ axis)
            if min(cos_p, cos_q) < cos_cone:
                continue
            grasp_pose = self._pose((p + hit) / 2, axis)
            if grasp_pose is None:
                continue
            depth = self._depth(world, grasp_pose)
            if depth > self.max_depth:
                continue
            if self.pad_support(world, grasp_pose, width) < self.min_pad_support:
                continue
            score = (min(cos_p, cos_q) - cos_cone) / (1 - cos_cone)
            out.append(Grasp(grasp_pose, width, float(score), name, depth))
        return out

    def _pose(self, centre: np.ndarray, axis: np.ndarray) -> np.ndarray | None:
        """Grip-site pose closing along ``axis`` and approaching from above, or None."""
        approach = DOWN - (DOWN @ axis) * axis
        if np.linalg.norm(approach) < math.sin(math.radians(90 - self.max_axis_tilt)):
            return None
        z = approach / np.linalg.norm(approach)
        x = axis if axis[1] >= 0 else -axis  # the jaws are symmetric: one canonical sign
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        pose[:3, 3] = centre
        return pose

    def pad_support(self, world: trimesh.Trimesh, grasp_pose: np.ndarray, width: float) -> float:
        """The share of the pad's width the surface touches, the smaller of the two pads.

        Rays are cast from a grid over each pad's face, along the closing axis from 1 cm
        outside the contact, as the closing pad sweeps. The pad first touches the nearest
        hit; the surface touches it where it lies within :attr:`contact_tolerance` of that
        plane. The extent of those points across the pad (not along the approach axis:
        how deep the pad reaches is tactile regrasping's to correct) is the support. A flat
        face gives 1, a concave corner 1 (the pad rests on both faces), a convex corner or a
        ridge a line (0.1-0.3).
        """
        x, y, z, centre = grasp_pose[:3, 0], grasp_pose[:3, 1], grasp_pose[:3, 2], grasp_pose[:3, 3]
        across = np.linspace(-self.pad_width / 2, self.pad_width / 2, 9)
        along = self.pad_centre + np.linspace(-self.pad_length / 2, self.pad_length / 2, 5)
        u, v = (a.ravel() for a in np.meshgrid(across, along))
        reach = width / 2 + 0.01
        support = 1.0
        for side in (1.0, -1.0):
            origins = centre + side * reach * x + u[:, None] * y + v[:, None] * z
            directions = np.tile(-side * x, (len(u), 1))
            hits, rays, _ = world.ray.intersects_location(origins, directions, multiple_hits=False)
            distance = (hits - origins[rays]) @ (-side * x)
            near = distance <= reach  # on this side of the grasp's mid-plane
            if not near.any():
                return 0.0
            rays, distance = rays[near], distance[near]
            touching = u[rays[distance <= distance.min() + self.contact_tolerance]]
            support = min(support, float(touching.max() - touching.min()) / self.pad_width)
        return support

    def _depth(self, world: trimesh.Trimesh, grasp_pose: np.ndarray) -> float:
        """Distance from the grip site to where the object ends towards the palm (0 when
        the grip site lies outside the object already)."""
        back = -grasp_pose[:3, 2]
        origin = grasp_pose[:3, 3][None]
        hits, _, _ = world.ray.intersects_location(origin, back[None], multiple_hits=True)
        if len(hits) == 0:
            return 0.0
        return float(np.max((hits - origin) @ back))


@dataclass
class PointCloudPlanner:
    """Grasps sampled on the target's point cloud from the scene RGB-D camera.

    The robot's own view of the scene, as the dissertation's Contact-GraspNet gets it: the
    camera's render (:meth:`~robossl_pvp.tasks.base.PvpTask.scene_rgbd`), the objects found in it
    (:func:`robossl_pvp.perception.detect`; masks from the segmentation render, our stand-in
    for Grounding-DINO + SAM), the language target resolved against those detections (an
    object the camera does not see cannot be a target), and grasps sampled on the masked
    points only. Nothing reads the simulator's poses, meshes or masses.

    A grasp from above is sampled the antipodal way on a one-view cloud: a seed point's
    column (points within ``column_radius`` horizontally) gives the local top, the finger
    pads' slab below it (``depth`` drawn in ``[0, max_depth]``) gives the cross-section the
    pads would squeeze, its thinnest horizontal direction (the minor axis of the slab's
    horizontal spread) the closing axis and its extent along that axis the width; the two
    sides of the cross-section must lean no more than the friction cone's half-angle from
    the closing axis's normal plane (the antipodal condition, fitted on each side's points
    where they span ``min_side_span`` in height; a side the view cannot fit counts as half
    a score), and the points must cover the pad across its width (``min_pad_support``).
    The centre of mass is estimated as the middle of the visible points' bounding box
    (:attr:`~robossl_pvp.perception.Detection.centre`): its moment about the
    contact axis per unit weight must stay under ``max_moment_arm`` (see the module's
    docstring for why). The errors this view makes (pixel footprint ~2 mm at 0.6 m, the
    unseen back of the object, a centre of mass guessed from what is visible) are the
    perception errors the grasps carry.

    Args:
        num_samples: seed points drawn per target object.
        friction: Coulomb coefficient; the cone's half-angle is ``atan(friction)``.
        min_width, max_width: the cross-section's extent the fingers can close on.
        max_depth: deepest grip site below the local top (the Panda's pads span ~4 cm).
        column_radius: horizontal radius of the seed's column (m).
        pad_length, pad_centre, pad_width: the pad along the approach (its centre from the
            grip site, negative towards the palm) and across the finger (m).
        min_pad_support: the share of the pad's width the cross-section must span.
        max_moment_arm: see :class:`AntipodalPlanner`.
        min_side_span: height a side's points must span for its lean to be fitted (m).
        image_size: ``(height, width)`` of the render planned on.
    """

    num_samples: int = 128
    friction: float = 0.5
    min_width: float = 0.002
    max_width: float = 0.075
    max_depth: float = 0.03
    column_radius: float = 0.02
    pad_length: float = 0.016
    pad_centre: float = -0.0036
    pad_width: float = 0.016
    min_pad_support: float = 0.5
    max_moment_arm: float = 0.015
    min_side_span: float = 0.004
    image_size: tuple[int, int] = (240, 320)

    def plan(self, task: Any, physics: Any, target: str, random_state: Any) -> list[Grasp]:
        """Grasps on what the camera sees of the objects ``target`` names, best first.

        Raises:
            ConfigError: no object the camera sees answers to ``target`` (the message lists
                what it sees); the collection cycle counts that as no graspable target.
        """
        from robossl_pvp.perception import detect
        from robossl_pvp.tasks.language import resolve_target

        view = task.scene_rgbd(physics, *self.image_size)
        detections = detect(view, {o.name: o.kind for o in task.objects})
        names = set(resolve_target(target, detections))
        rng = np.random.default_rng(random_state)
        grasps: list[Grasp] = []
        for detection in detections:
            if detection.name in names:
                found = self.grasps_on_points(
                    detection.points, detection.centre, detection.name, rng
                )
                grasps += [replace(g, segment=detection.segment) for g in found]
        return sorted(grasps, key=lambda g: -g.score)

    def grasps_on_points(
        self, points: np.ndarray, com: np.ndarray, name: str, rng: np.random.Generator
    ) -> list[Grasp]:
        """Grasps from above on one object's world points ``(N, 3)``; ``com``: its centre of
        mass as estimated from the view."""
        from scipy.spatial import cKDTree

        if len(points) < 10:
            return []
        tree = cKDTree(points[:, :2])
        cone = math.atan(self.friction)
        out = []
        for seed in rng.choice(len(points), size=min(self.num_samples, len(points)), replace=False):
            column = points[tree.query_ball_point(points[seed, :2], self.column_radius)]
            top = column[np.argmax(column[:, 2])]
            depth = float(rng.uniform(0.0, self.max_depth))
            centre_z = top[2] - depth
            low = centre_z - (self.pad_length / 2 + self.pad_centre)
            slab = column[column[:, 2] >= low]
            if len(slab) < 10:
                continue
            grasp = self._grasp_on_slab(slab, top, centre_z, com, cone)
            if grasp is not None:
                pose, width, score = grasp
                out.append(Grasp(pose, width, score, name, depth))
        return out

    def _grasp_on_slab(self, slab, top, centre_z, com, cone):
        """``(pose, width, score)`` of the pinch across ``slab``, or None."""
        flat = slab[:, :2] - slab[:, :2].mean(axis=0)
        _, vectors = np.linalg.eigh(flat.T @ flat)
        axis = np.array([*vectors[:, 0], 0.0])
        along = np.array([*vectors[:, 1], 0.0])
        across = slab @ axis
        width = float(across.max() - across.min())
        if not self.min_width <= width <= self.max_width:
            return None
        spread = slab @ along - top @ along
        support = float(
            min(spread.max(), self.pad_width / 2) - max(spread.min(), -self.pad_width / 2)
        )
        if support / self.pad_width < self.min_pad_support:
            return None
        centre = top + ((across.max() + across.min()) / 2 - top @ axis) * axis
        centre[2] = centre_z
        if abs(axis @ np.cross(com - centre, DOWN)) > self.max_moment_arm:
            return None
        score = 1.0
        for lean in self._side_leans(slab[:, 2], across):
            if lean is None:
                score -= 0.25
            elif lean > cone:
                return None
            else:
                score -= 0.5 * lean / cone
        x = axis if axis[1] >= 0 else -axis
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([x, np.cross(DOWN, x), DOWN])
        pose[:3, 3] = centre
        return pose, width, score

    def _side_leans(self, heights: np.ndarray, across: np.ndarray) -> list[float | None]:
        """How far (rad) each side of the cross-section leans from vertical: the outermost
        point of each 1 mm height bin, fitted by a line; None where they span too little."""
        bins = np.floor((heights - heights.min()) / 0.001).astype(int)
        leans: list[float | None] = []
        for outer in (np.min, np.max):
            levels = np.unique(bins)
            if len(levels) < 3 or np.ptp(heights) < self.min_side_span:
                leans.append(None)
                continue
            z = np.array([heights[bins == b].mean() for b in levels])
            edge = np.array([outer(across[bins == b]) for b in levels])
            leans.append(math.atan(abs(np.polyfit(z, edge, 1)[0])))
        return leans
