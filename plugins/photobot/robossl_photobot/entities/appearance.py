"""Colours and textures: the appearance variation that makes cross-scene matching hard.

Section 6.3.3's premise is that the reference and the current scene hold *semantically*
similar objects that look different, so local appearance (SIFT) fails across scenes. Every
material here is drawn from ``random_state``: a colour from a small named palette (so
captions can say "a red mug"), jittered, and one of MuJoCo's procedural textures (flat,
checker, gradient, or flat with random speckle), all as ``cube`` textures, which MuJoCo maps
onto every primitive geom type.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PALETTE", "SKIN_TONES", "add_material", "colour"]

#: Named base colours, RGB in [0, 1].
PALETTE: dict[str, tuple[float, float, float]] = {
    "red": (0.78, 0.12, 0.12),
    "orange": (0.92, 0.5, 0.1),
    "yellow": (0.93, 0.82, 0.18),
    "green": (0.2, 0.6, 0.25),
    "teal": (0.1, 0.55, 0.55),
    "blue": (0.15, 0.3, 0.75),
    "purple": (0.5, 0.25, 0.65),
    "pink": (0.92, 0.55, 0.7),
    "brown": (0.5, 0.32, 0.18),
    "white": (0.92, 0.92, 0.9),
    "grey": (0.5, 0.5, 0.52),
    "black": (0.1, 0.1, 0.11),
}

SKIN_TONES = ((0.96, 0.8, 0.69), (0.87, 0.67, 0.52), (0.68, 0.48, 0.34), (0.45, 0.3, 0.2))

_TEXTURES = ("flat", "checker", "gradient", "speckle")


def colour(random_state: np.random.RandomState, names=None) -> tuple[str, np.ndarray]:
    """A palette colour (from ``names`` if given), jittered by a few percent."""
    names = list(PALETTE) if names is None else list(names)
    name = names[random_state.randint(len(names))]
    rgb = np.clip(np.array(PALETTE[name]) + random_state.uniform(-0.05, 0.05, 3), 0, 1)
    return name, rgb


def add_material(
    root, name: str, rgb: np.ndarray, random_state: np.random.RandomState, textured=True
):
    """A material ``name`` of base colour ``rgb`` with a random procedural texture.

    Returns the material element (geoms take it as ``material=``).
    """
    kind = _TEXTURES[random_state.randint(len(_TEXTURES))] if textured else "flat"
    rgb = np.asarray(rgb, float)
    second = np.clip(rgb * random_state.uniform(0.55, 0.8) + random_state.uniform(0, 0.15), 0, 1)
    if kind == "flat":
        return root.asset.add("material", name=name, rgba=[*rgb, 1.0], specular=0.2)
    texture = {"type": "cube", "width": 64, "height": 64, "rgb1": rgb, "rgb2": second}
    if kind == "speckle":
        texture.update(builtin="flat", mark="random", random=0.05, markrgb=second)
    else:
        texture.update(builtin=kind)
    tex = root.asset.add("texture", name=name, **texture)
    repeat = [random_state.randint(1, 5)] * 2
    return root.asset.add("material", name=name, texture=tex, texrepeat=repeat, specular=0.2)
