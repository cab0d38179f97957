"""The studio's room (floor, three walls, lights) and the table the objects stand on.

The room is closed on the sides the camera can face, so every pixel hits a surface and
depth is defined everywhere a real RGB-D camera would see something. Floor and wall
materials vary per scene like the objects'. No light casts shadows: under software EGL
(this machine) a shadow map tripled the frame time (108 against 32 ms at 64 x 85 px,
``plugins/photobot/benchmarks/render.py``).
"""

from __future__ import annotations

import numpy as np
from dm_control import composer, mjcf

from robossl_photobot.entities.appearance import add_material, colour
from robossl_photobot.entities.base import StaticEntity, add_scene_geom

__all__ = ["Room", "Table"]


class Room(composer.Arena):
    """Floor and walls around the workspace; holds the other entities.

    Args:
        random_state: draws the floor and wall materials.
        half_extent: ``(x, y)`` half sizes of the floor, metres; the arm stands near
            ``x = 0`` facing +x, the walls are at ``x = +half_extent[0]`` and
            ``y = +-half_extent[1]`` (and behind the arm at ``x = -half_extent[0]``).
        height: wall height, metres.
        offscreen: the largest image side to render (MuJoCo's offscreen buffer size).
        light_gain: scales the two lights' and the headlight's intensity.
        light_shift: ``(x, y)`` metres added to both lights' positions.
    """

    def _build(
        self,
        random_state,
        half_extent=(2.2, 1.8),
        height=2.6,
        offscreen=1024,
        light_gain=1.0,
        light_shift=(0.0, 0.0),
    ):
        self._mjcf_root = mjcf.RootElement(model="studio")
        self._mjcf_root.visual.__getattr__("global").offwidth = offscreen
        self._mjcf_root.visual.__getattr__("global").offheight = offscreen
        self._mjcf_root.visual.map.znear = 0.01
        self._mjcf_root.option.gravity = [0, 0, 0]  # the scene is static, the arm kinematic
        headlight = self._mjcf_root.visual.headlight
        gain = float(light_gain)
        headlight.ambient, headlight.diffuse = [0.35 * gain] * 3, [0.3 * gain] * 3
        headlight.specular = [0] * 3
        sx, sy = light_shift
        hx, hy = half_extent
        world = self._mjcf_root.worldbody
        _, floor_rgb = colour(random_state, ["grey", "brown", "white", "blue"])
        floor = add_material(self._mjcf_root, "floor", floor_rgb * 0.8, random_state)
        add_scene_geom(world, name="floor", type="plane", size=[hx, hy, 0.1], material=floor)
        _, wall_rgb = colour(random_state, ["white", "grey", "yellow", "teal", "pink"])
        wall = add_material(self._mjcf_root, "wall", wall_rgb, random_state)
        for name, pos, size in (
            ("wall_back", [hx, 0, height / 2], [0.02, hy, height / 2]),
            ("wall_front", [-hx, 0, height / 2], [0.02, hy, height / 2]),
            ("wall_left", [0, hy, height / 2], [hx, 0.02, height / 2]),
            ("wall_right", [0, -hy, height / 2], [hx, 0.02, height / 2]),
        ):
            add_scene_geom(world, name=name, type="box", pos=pos, size=size, material=wall)
        world.add(
            "light",
            pos=[0.5 + sx, sy, height],
            dir=[0.3, 0, -1],
            diffuse=[0.5 * gain] * 3,
            specular=[0.1] * 3,
            castshadow=False,
        )
        world.add(
            "light",
            pos=[-0.5 + sx, 1.0 + sy, height],
            dir=[0.6, -0.4, -1],
            diffuse=[0.25 * gain] * 3,
            specular=[0] * 3,
            castshadow=False,
        )

    @property
    def background_geoms(self) -> list:
        """Floor and walls: the segmentation's background."""
        return list(self._mjcf_root.worldbody.find_all("geom", immediate_children_only=True))


class Table(StaticEntity):
    """A rectangular table (top and four legs) with a random wood-like or painted finish.

    ``top_z`` is the height of its top surface and ``half_size`` the top's ``(x, y)`` half
    extents, both in the table's frame (the task places it on the floor).
    """

    category = "table"

    def _build(self, random_state, half_size=(0.28, 0.45), top_z=0.74, thickness=0.03):
        self._mjcf_root = mjcf.RootElement(model="table")
        self.half_size, self.top_z = np.asarray(half_size, float), float(top_z)
        _, rgb = colour(random_state, ["brown", "white", "grey", "black", "orange"])
        finish = add_material(self._mjcf_root, "table", rgb, random_state)
        body = self._mjcf_root.worldbody
        hx, hy = half_size
        add_scene_geom(
            body,
            name="top",
            type="box",
            material=finish,
            size=[hx, hy, thickness / 2],
            pos=[0, 0, top_z - thickness / 2],
        )
        leg = (top_z - thickness) / 2
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            add_scene_geom(
                body,
                name=f"leg{i}",
                type="box",
                material=finish,
                size=[0.025, 0.025, leg],
                pos=[sx * (hx - 0.04), sy * (hy - 0.04), leg],
            )
