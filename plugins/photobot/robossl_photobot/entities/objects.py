"""The object catalogue: mugs, books, plates, utensils, plants and distractors.

Each category is a small builder of primitive geoms whose proportions, colour and texture
are drawn from ``random_state``, so two mugs share what makes them mugs (a cylinder with a
handle) and little else: the cross-scene setting of section 6.3.3. Objects stand (or lie)
on their local ``z = 0`` plane, centred on the origin; the task places them on the table.
The ``centre`` site is the object's labelled keypoint (the middle of its bounding box).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from dm_control import mjcf

from robossl_photobot.entities.appearance import PALETTE, add_material, colour
from robossl_photobot.entities.base import StaticEntity, add_scene_geom

__all__ = ["CATEGORIES", "DISTRACTORS", "CatalogueObject"]


class CatalogueObject(StaticEntity):
    """One object of the catalogue.

    Args:
        category: a key of :data:`CATEGORIES`.
        random_state: draws its proportions, colour and texture.
        name: the instance name (``mug_0``), also its keypoint label.

    Attributes:
        category, name, colour_name: what captions and segmentation call it.
        radius: radius of its footprint on the table, metres (placement keeps them apart).
        centre: the site at the middle of its bounding box.
    """

    def _build(self, category: str, random_state: np.random.RandomState, name: str):
        if category not in CATEGORIES:
            raise ValueError(
                f"unknown catalogue category {category!r}; known: {sorted(CATEGORIES)}"
            )
        self._mjcf_root = mjcf.RootElement(model=name)
        self.category, self.name = category, name
        body = self._mjcf_root.worldbody
        self.colour_name, self.radius, centre_z = CATEGORIES[category](
            self._mjcf_root, body, random_state
        )
        self.centre = body.add(
            "site", name="centre", pos=[0, 0, centre_z], size=[0.005], rgba=[0, 0, 0, 0]
        )


Builder = Callable[[mjcf.RootElement, object, np.random.RandomState], tuple[str, float, float]]


def _painted(root, random_state, names=None, textured=True):
    name, rgb = colour(random_state, names)
    return name, add_material(root, f"paint{len(root.asset.material)}", rgb, random_state, textured)


def _plain(root, rgb):
    return root.asset.add("material", name=f"plain{len(root.asset.material)}", rgba=[*rgb, 1])


def _mug(root, body, rs):
    r, h = rs.uniform(0.035, 0.05), rs.uniform(0.08, 0.12)
    name, paint = _painted(root, rs)
    add_scene_geom(body, type="cylinder", size=[r, h / 2], pos=[0, 0, h / 2], material=paint)
    coffee = _plain(root, (0.25, 0.13, 0.05))
    add_scene_geom(
        body, type="cylinder", size=[r * 0.85, 0.002], pos=[0, 0, h + 0.001], material=coffee
    )
    hx, lo, hi, t = r + 0.022, 0.28 * h, 0.78 * h, 0.007
    add_scene_geom(body, type="capsule", fromto=[hx, 0, lo, hx, 0, hi], size=[t], material=paint)
    for z in (lo, hi):
        add_scene_geom(
            body, type="capsule", fromto=[r - 0.004, 0, z, hx, 0, z], size=[t], material=paint
        )
    return name, r + 0.03, h / 2


def _book(root, body, rs):
    length, width, thick = rs.uniform(0.15, 0.24), rs.uniform(0.1, 0.17), rs.uniform(0.02, 0.05)
    name, cover = _painted(root, rs)
    pages = _plain(root, (0.95, 0.93, 0.85))
    add_scene_geom(
        body, type="box", size=[length / 2, width / 2, 0.0025], pos=[0, 0, 0.0025], material=cover
    )
    add_scene_geom(
        body,
        type="box",
        size=[length / 2, width / 2, 0.0025],
        pos=[0, 0, thick - 0.0025],
        material=cover,
    )
    add_scene_geom(
        body,
        type="box",
        size=[length / 2, 0.0025, thick / 2],
        pos=[0, -width / 2, thick / 2],
        material=cover,
    )
    add_scene_geom(
        body,
        type="box",
        size=[length / 2 - 0.004, width / 2 - 0.004, thick / 2 - 0.004],
        pos=[0, 0.002, thick / 2],
        material=pages,
    )
    return name, 0.5 * np.hypot(length, width), thick / 2


def _plate(root, body, rs):
    r = rs.uniform(0.09, 0.13)
    name, paint = _painted(root, rs, ["white", "blue", "yellow", "green", "grey", "pink"])
    add_scene_geom(body, type="cylinder", size=[0.6 * r, 0.003], pos=[0, 0, 0.003], material=paint)
    add_scene_geom(body, type="cylinder", size=[r, 0.004], pos=[0, 0, 0.01], material=paint)
    return name, r, 0.007


def _metal(root, rs):
    name = ["grey", "white", "black"][rs.randint(3)]
    return name, _plain(root, np.clip(np.array(PALETTE[name]) + rs.uniform(-0.05, 0.05, 3), 0, 1))


def _fork(root, body, rs):
    name, metal = _metal(root, rs)
    handle = rs.uniform(0.1, 0.13)
    add_scene_geom(
        body, type="box", size=[handle / 2, 0.007, 0.003], pos=[-0.03, 0, 0.003], material=metal
    )
    neck = handle / 2 - 0.03
    add_scene_geom(
        body, type="box", size=[0.012, 0.013, 0.003], pos=[neck + 0.012, 0, 0.003], material=metal
    )
    for y in (-0.0105, -0.0035, 0.0035, 0.0105):
        add_scene_geom(
            body,
            type="box",
            size=[0.018, 0.0022, 0.002],
            pos=[neck + 0.042, y, 0.003],
            material=metal,
        )
    return name, 0.11, 0.003


def _knife(root, body, rs):
    name, metal = _metal(root, rs)
    _, grip = _painted(root, rs, ["black", "brown", "white"], textured=False)
    add_scene_geom(
        body, type="box", size=[0.045, 0.009, 0.005], pos=[-0.055, 0, 0.005], material=grip
    )
    blade = rs.uniform(0.08, 0.11)
    add_scene_geom(
        body,
        type="box",
        size=[blade / 2, 0.011, 0.0015],
        pos=[blade / 2 - 0.01, 0, 0.003],
        material=metal,
    )
    return name, 0.11, 0.004


def _spoon(root, body, rs):
    name, metal = _metal(root, rs)
    add_scene_geom(
        body, type="box", size=[0.055, 0.006, 0.0025], pos=[-0.03, 0, 0.003], material=metal
    )
    add_scene_geom(
        body, type="ellipsoid", size=[0.028, 0.019, 0.006], pos=[0.05, 0, 0.006], material=metal
    )
    return name, 0.1, 0.005


def _plant(root, body, rs):
    r, h = rs.uniform(0.045, 0.07), rs.uniform(0.08, 0.12)
    _, pot = _painted(root, rs, ["orange", "brown", "white", "grey", "blue"])
    add_scene_geom(body, type="cylinder", size=[r, h / 2], pos=[0, 0, h / 2], material=pot)
    add_scene_geom(
        body,
        type="cylinder",
        size=[r * 0.9, 0.003],
        pos=[0, 0, h + 0.002],
        material=_plain(root, (0.25, 0.17, 0.1)),
    )
    name, leaves = _painted(root, rs, ["green", "teal", "yellow"])
    top = h
    for _ in range(rs.randint(4, 8)):
        offset = rs.uniform(-0.7, 0.7, 2) * r
        size = rs.uniform(0.025, 0.05)
        z = h + rs.uniform(0.03, 0.12)
        top = max(top, z + size)
        add_scene_geom(
            body,
            type="ellipsoid",
            size=[size, size * 0.8, size * 1.3],
            pos=[offset[0], offset[1], z],
            material=leaves,
        )
    return name, max(r, 0.07), top / 2


def _cellphone(root, body, rs):
    name, case = _painted(root, rs, ["black", "white", "blue", "pink", "grey"], textured=False)
    add_scene_geom(body, type="box", size=[0.037, 0.075, 0.004], pos=[0, 0, 0.004], material=case)
    add_scene_geom(
        body,
        type="box",
        size=[0.033, 0.068, 0.0005],
        pos=[0, 0, 0.0085],
        material=_plain(root, (0.05, 0.08, 0.15)),
    )
    return name, 0.085, 0.004


def _bottle(root, body, rs):
    r, h = rs.uniform(0.03, 0.045), rs.uniform(0.15, 0.25)
    name, glass = _painted(root, rs, ["green", "blue", "white", "brown", "teal"])
    add_scene_geom(body, type="cylinder", size=[r, 0.35 * h], pos=[0, 0, 0.35 * h], material=glass)
    add_scene_geom(
        body, type="cylinder", size=[0.4 * r, 0.15 * h], pos=[0, 0, 0.85 * h], material=glass
    )
    add_scene_geom(
        body,
        type="cylinder",
        size=[0.45 * r, 0.01],
        pos=[0, 0, h + 0.01],
        material=_plain(root, PALETTE["red"]),
    )
    return name, r, (h + 0.02) / 2


def _ball(root, body, rs):
    r = rs.uniform(0.03, 0.05)
    name, paint = _painted(root, rs)
    add_scene_geom(body, type="sphere", size=[r], pos=[0, 0, r], material=paint)
    return name, r, r


def _box(root, body, rs):
    size = rs.uniform([0.03, 0.03, 0.02], [0.07, 0.07, 0.06])
    name, paint = _painted(root, rs)
    add_scene_geom(body, type="box", size=size, pos=[0, 0, size[2]], material=paint)
    return name, float(np.hypot(size[0], size[1])), float(size[2])


def _vase(root, body, rs):
    r, h = rs.uniform(0.04, 0.06), rs.uniform(0.14, 0.22)
    name, paint = _painted(root, rs)
    add_scene_geom(body, type="ellipsoid", size=[r, r, h / 2], pos=[0, 0, h / 2], material=paint)
    add_scene_geom(body, type="cylinder", size=[0.45 * r, 0.02], pos=[0, 0, h], material=paint)
    return name, r, (h + 0.02) / 2


#: Category -> builder ``(root, body, random_state) -> (colour name, footprint radius, centre z)``.
CATEGORIES: dict[str, Builder] = {
    "mug": _mug,
    "book": _book,
    "plate": _plate,
    "fork": _fork,
    "knife": _knife,
    "spoon": _spoon,
    "plant": _plant,
    "cellphone": _cellphone,
    "bottle": _bottle,
    "ball": _ball,
    "box": _box,
    "vase": _vase,
}

#: Categories that only ever appear as clutter (never the subject of a preset scene).
DISTRACTORS = ("bottle", "ball", "box", "vase")
