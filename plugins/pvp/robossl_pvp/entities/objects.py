"""The objects that are picked and placed: plates, bowls, cups and coasters.

Each object is a free body whose collision geometry is also what is rendered, and exposes
the same geometry as a ``trimesh.Trimesh`` in its own frame (:attr:`PvpObject.mesh`) for the
grasp planner, so a grasp sampled on the mesh is a grasp on what the simulator simulates.

A plate is a convex disc with a chamfered rim (thick in the middle, thin at the edge), the
shape of a real plate's rim as far as a pinch grasp sees it: a deep grasp squeezes the flat
faces, a shallow one squeezes the inclined chamfer, whose normals push the plate out of the
fingers (a wedge), so a shallow grasp slips under load while a deep one holds. Bowls and cups
are rings of convex wall sectors on a disc, so the fingers can pinch a wall (a single convex
mesh would be a solid); the sectors tile the ring exactly, its faces flat between the
corners of a regular polygon. Objects carry the contact friction (``priority`` over the
finger pads), so a plate's friction coefficient is the one its grasp feels.
"""

from __future__ import annotations

import numpy as np
import trimesh
from dm_control import composer, mjcf

from robossl_pvp.entities.panda import OBJECT_CONTYPE

__all__ = ["COLOURS", "Bowl", "Coaster", "Cup", "Plate", "PvpObject"]

#: Colour names a language target may use, and their RGBA.
COLOURS = {
    "red": (0.8, 0.15, 0.12, 1.0),
    "green": (0.2, 0.65, 0.25, 1.0),
    "blue": (0.15, 0.3, 0.85, 1.0),
    "yellow": (0.9, 0.8, 0.15, 1.0),
    "white": (0.92, 0.92, 0.9, 1.0),
    "orange": (0.95, 0.5, 0.1, 1.0),
    "purple": (0.55, 0.25, 0.7, 1.0),
    "black": (0.1, 0.1, 0.1, 1.0),
}


class PvpObject(composer.Entity):
    """A rigid free object: name, colour, collision geoms and their mesh for the planner."""

    kind = "object"

    def _build(self, name: str, colour: str = "white", **geometry):
        self._mjcf_root = mjcf.RootElement(model=name.replace(" ", "_"))
        self.name, self.colour = name, colour
        self.body = self._mjcf_root.worldbody.add("body", name="body")
        self.geoms: list = []
        self._parts: list[trimesh.Trimesh] = []
        self._make(**geometry)
        self.set_colour(colour)

    def _make(self, **geometry) -> None:
        raise NotImplementedError

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The object's body and geoms (its free joint is added by the arena)."""
        return self._mjcf_root

    @property
    def mesh(self) -> trimesh.Trimesh:
        """The collision geometry as one mesh in the object's frame, metres."""
        return trimesh.util.concatenate(self._parts)

    def set_colour(self, colour: str) -> None:
        """Recolour every geom (a model change: takes effect at the next compile)."""
        self.colour = colour
        for geom in self.geoms:
            geom.rgba = COLOURS[colour]

    def _add_geom(self, part: trimesh.Trimesh, mass: float, friction: float, **attributes):
        geom = self.body.add(
            "geom",
            mass=mass,
            friction=[friction, 0.005, 0.0001],
            priority=1,
            contype=OBJECT_CONTYPE,
            conaffinity=1 | OBJECT_CONTYPE,
            condim=4,
            **attributes,
        )
        self.geoms.append(geom)
        self._parts.append(part)
        return geom

    def _add_mesh(self, name: str, part: trimesh.Trimesh, mass: float, friction: float):
        """A convex mesh geom of ``part`` (object frame)."""
        asset = self._mjcf_root.asset.add(
            "mesh", name=name, vertex=part.vertices.ravel(), face=part.faces.ravel()
        )
        self._add_geom(part, mass, friction, type="mesh", mesh=asset)

    def _add_disc(self, radius: float, half_height: float, z: float, mass, friction):
        part = trimesh.creation.cylinder(radius=radius, height=2 * half_height, sections=32)
        part.apply_translation([0, 0, z])
        self._add_geom(
            part, mass, friction, type="cylinder", size=[radius, half_height], pos=[0, 0, z]
        )


class Plate(PvpObject):
    """A plate: a convex disc of ``radius`` with a chamfered rim, its axis along local z."""

    kind = "plate"

    def _make(self, **geometry) -> None:
        self._asset = self._mjcf_root.asset.add("mesh", name="plate")
        self._geom = self._add_geom(trimesh.Trimesh(), 0.1, 0.5, type="mesh", mesh=self._asset)
        self.configure(**geometry)

    def configure(
        self,
        radius: float = 0.1,
        thickness: float = 0.012,
        chamfer: float = 0.01,
        edge: float = 0.001,
        mass: float = 0.35,
        friction: float = 0.7,
    ) -> None:
        """Set the plate's shape, mass and friction (model changes: take effect at compile).

        The rim's chamfer makes an angle ``atan((thickness - edge) / 2 / chamfer)`` with the
        faces (29 deg by default): a pinch on it alone is pushed out unless the friction
        coefficient exceeds that angle's tangent with margin for the load.
        """
        self.radius, self.thickness, self.chamfer = radius, thickness, chamfer
        self.mass, self.friction = mass, friction
        angles = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        layers = [(radius - chamfer, -thickness / 2), (radius - chamfer, thickness / 2)]
        layers += [(radius, -edge / 2), (radius, edge / 2)]
        vertices = np.concatenate([np.column_stack([ring * r, np.full(40, z)]) for r, z in layers])
        hull = trimesh.Trimesh(vertices).convex_hull
        self._asset.vertex = hull.vertices.ravel()
        self._asset.face = hull.faces.ravel()
        self._geom.mass = mass
        self._geom.friction = [friction, 0.005, 0.0001]
        self._parts[:] = [hull]


class Bowl(PvpObject):
    """A bowl: a ring of wall boxes on a disc, open at the top."""

    kind = "bowl"

    def _make(self, radius=0.065, height=0.05, wall=0.006, mass=0.3, friction=0.7, segments=16):
        _ring(self, radius, height, wall, mass, friction, segments)


class Cup(PvpObject):
    """A cup (no handle): a narrower, taller ring of wall boxes on a disc."""

    kind = "cup"

    def _make(self, radius=0.038, height=0.09, wall=0.005, mass=0.2, friction=0.7, segments=12):
        _ring(self, radius, height, wall, mass, friction, segments)


class Coaster(PvpObject):
    """A coaster: a thin disc."""

    kind = "coaster"

    def _make(self, radius=0.05, thickness=0.006, mass=0.05, friction=0.8):
        self._add_disc(radius, thickness / 2, thickness / 2, mass, friction)


def _ring(obj: PvpObject, radius, height, wall, mass, friction, segments) -> None:
    """Walls of ``segments`` convex sectors around a bottom disc; the frame's origin is the
    bottom. Sector ``k`` spans the angles between the polygon's corners ``k +- 1/2`` (so its
    faces' centres lie at ``2 pi k / segments``), outer corners at ``radius``, inner ones at
    ``radius - wall``. Overlapping boxes (the earlier walls) stuck each box's corner 1.1-1.3
    mm out past its neighbour's face, where the outer pad of most wall grasps rested on a
    line (plugins/pvp/docs/results.md)."""
    bottom = 0.004
    obj._add_disc(radius, bottom / 2, bottom / 2, mass * 0.3, friction)
    step = 2 * np.pi / segments
    for k in range(segments):
        angles = step * (k + np.array([-0.5, 0.5]))
        ring = np.column_stack([np.cos(angles), np.sin(angles)])
        corners = np.concatenate([ring * radius, ring * (radius - wall)])
        vertices = np.concatenate(
            [np.column_stack([corners, np.full(4, z)]) for z in (0.0, height)]
        )
        obj._add_mesh(
            f"wall_{k}", trimesh.Trimesh(vertices).convex_hull, mass * 0.7 / segments, friction
        )
