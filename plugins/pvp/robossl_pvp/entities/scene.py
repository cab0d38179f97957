"""The fixed scene: the workspace arena with its table, the dish rack and the RGB-D camera."""

from __future__ import annotations

import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable

__all__ = ["DishRack", "SceneCamera", "SceneCameraObservables", "Table", "Workspace"]


class Workspace(composer.Arena):
    """Lights, a floor and the physics options every PvP scene shares.

    Timestep 2 ms: the impedance controller runs at every physics step (500 Hz, the rate a
    Panda's torque interface is commonly driven at), and the finger actuators' gains are
    stable at it. ``multiccd`` gives flat-on-flat contacts (finger pad on a plate face)
    several contact points, so a contact has an area, not just a point.
    """

    def _build(self, name: str = "pvp"):
        self._mjcf_root = mjcf.RootElement(model=name)
        self._mjcf_root.option.timestep = 0.002
        self._mjcf_root.option.integrator = "implicitfast"
        self._mjcf_root.option.flag.multiccd = "enable"
        self._mjcf_root.visual.__getattr__("global").offwidth = 640
        self._mjcf_root.visual.__getattr__("global").offheight = 480
        headlight = self._mjcf_root.visual.headlight
        headlight.ambient, headlight.diffuse, headlight.specular = [0.35] * 3, [0.45] * 3, [0] * 3
        worldbody = self._mjcf_root.worldbody
        worldbody.add(
            "geom", type="plane", size=[3, 3, 0.1], pos=[0, 0, -0.75], rgba=[0.5, 0.5, 0.52, 1]
        )
        worldbody.add("light", pos=[0.3, 0, 2.0], dir=[0, 0, -1], castshadow=False)


class Table(composer.Entity):
    """A table slab whose top surface is its frame's z = 0."""

    def _build(self, half_size=(0.6, 0.5), thickness: float = 0.04):
        self._mjcf_root = mjcf.RootElement(model="table")
        self.top = self._mjcf_root.worldbody.add(
            "geom",
            name="top",
            type="box",
            size=[half_size[0], half_size[1], thickness / 2],
            pos=[0, 0, -thickness / 2],
            rgba=[0.55, 0.42, 0.3, 1],
            friction=[0.8, 0.005, 0.0001],
        )

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The table slab."""
        return self._mjcf_root


class DishRack(composer.Entity):
    """A dish rack: a base, two rails the plates stand on, and a pair of tines per slot.

    Slots are evenly spaced along the rack's y axis; a plate stands in the x-z plane of its
    slot, resting on both rails (so it cannot roll) between tines that leave it a little
    play on each side (a plate leans on a tine, as in a real rack). The frame's origin is the
    middle of the base's top surface.
    """

    def _build(
        self,
        num_slots: int = 3,
        spacing: float = 0.09,
        gap: float = 0.02,
        rail_offset: float = 0.045,
        tine_height: float = 0.075,
        tine_offset: float = 0.065,
    ):
        self._mjcf_root = mjcf.RootElement(model="dish_rack")
        self.spacing, self.gap, self.tine_height = spacing, gap, tine_height
        self.rail_offset, self.rail_height = rail_offset, 0.012
        length = spacing * num_slots
        self.slot_y = (np.arange(num_slots) - (num_slots - 1) / 2) * spacing
        body = self._mjcf_root.worldbody
        grey = [0.7, 0.72, 0.75, 1]
        body.add("geom", type="box", size=[0.08, length / 2, 0.005], pos=[0, 0, -0.005], rgba=grey)
        for x in (-rail_offset, rail_offset):
            body.add(
                "geom",
                type="box",
                size=[0.006, length / 2, self.rail_height / 2],
                pos=[x, 0, self.rail_height / 2],
                rgba=grey,
            )
        tine = [0.004, 0.002, tine_height / 2]
        for y in self.slot_y:
            for side in (-1, 1):
                for x in (-tine_offset, tine_offset):
                    body.add(
                        "geom",
                        type="box",
                        size=tine,
                        pos=[x, y + side * (gap / 2 + tine[1]), tine_height / 2],
                        rgba=grey,
                    )

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The rack's base, rails and tines."""
        return self._mjcf_root

    def slot_pose(self, slot: int, radius: float, thickness: float) -> np.ndarray:
        """Rack-frame pose of a plate resting in ``slot``, leaning on its +y tines.

        The plate's axis (its local z) points along the rack's y; its rim rests on both
        rails, and it is tilted about the rack's x axis until its face touches the tines.
        """
        rest = self.rail_height + np.sqrt(radius**2 - self.rail_offset**2)
        lean = np.arcsin(np.clip((self.gap - thickness) / 2 / self.tine_height, 0, 0.5))
        pose = np.eye(4)
        # plate z -> rack y, then a lean about x: top of the plate towards +y
        c, s = np.cos(-np.pi / 2 - lean), np.sin(-np.pi / 2 - lean)
        pose[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
        pose[:3, 3] = [0, self.slot_y[slot] + rest * np.sin(lean), rest * np.cos(lean)]
        return pose


class SceneCamera(composer.Entity):
    """A fixed RGB-D camera looking down at the workspace, for grasp planning."""

    def _build(self, position=(0.5, 0.0, 0.5), target=(0.0, 0.0, 0.1), fovy: float = 50.0):
        self._mjcf_root = mjcf.RootElement(model="scene_camera")
        forward = np.asarray(target, float) - np.asarray(position, float)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0, 0, 1])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        self.fovy = fovy
        self.camera = self._mjcf_root.worldbody.add(
            "camera", name="scene", pos=position, xyaxes=np.concatenate([right, up]), fovy=fovy
        )

    def _build_observables(self) -> SceneCameraObservables:
        return SceneCameraObservables(self)

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The camera."""
        return self._mjcf_root


class SceneCameraObservables(composer.Observables):
    """The scene camera's colour and depth images (off unless a task enables them)."""

    @composer.observable
    def rgb(self) -> observable.MJCFCamera:
        """Colour, uint8 (H, W, 3)."""
        return observable.MJCFCamera(self._entity.camera, height=240, width=320)

    @composer.observable
    def depth(self) -> observable.MJCFCamera:
        """Depth along the optical axis, metres (H, W)."""
        return observable.MJCFCamera(self._entity.camera, height=240, width=320, depth=True)
