"""What the robot sees of the scene: the objects in the scene camera's RGB-D render.

The dissertation finds the objects a text names with Grounding-DINO (boxes from text) and
Segment Anything (a mask per box), and hands the masked point cloud to Contact-GraspNet
(section 5.3.1, Fig 5.3). Here the masks come from the simulator's segmentation render,
**our stand-in for Grounding-DINO + SAM**: it says which pixels belong to one object and of
what kind ("plate", "bowl"), as the detector's class label would. Everything else is
sensed: each object's points are its masked depth pixels back-projected through the
camera's intrinsics and pose (the mask eroded by a pixel first: a depth pixel on an
object's outline often sees past it, 6-7 of ~500-1400 per plate here), and its colour,
which names it ("blue plate"), is the palette colour of its masked pixels' median RGB. A
language target is resolved against these detections
(:func:`~robossl_pvp.tasks.language.resolve_target`), so an object the camera does not see
cannot be picked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_erosion

from robossl_pvp.entities import COLOURS
from robossl_pvp.tasks.rendering import SceneView

__all__ = ["Detection", "backproject", "detect", "nearest_colour"]


@dataclass(frozen=True)
class Detection:
    """One object as the camera sees it.

    Attributes:
        name: ``"<colour> <kind>"`` from the sensed colour and the stand-in's class label.
        kind: the class label of the segmentation stand-in (``"plate"``).
        colour: the palette colour nearest to the object's pixels.
        points: ``(N, 3)`` world points of its masked depth pixels, metres.
        pixels: how many pixels its mask covers.
        segment: the simulator's name of the segment (the stand-in's identity of the
            object); used only to score, never to decide.
    """

    name: str
    kind: str
    colour: str
    points: np.ndarray
    pixels: int
    segment: str

    @property
    def top(self) -> np.ndarray:
        """Mean of the points within 5 mm of the highest one: a plate's rim apex, a bowl's or
        cup's rim, which the camera sees whatever the neighbours hide of the rest (the
        middle plate's visible centre moved 2.3 cm when its neighbour was put back)."""
        near = self.points[self.points[:, 2] >= self.points[:, 2].max() - 0.005]
        return near.mean(axis=0)

    @property
    def centre(self) -> np.ndarray:
        """Middle of the visible points' bounding box (2nd-98th percentiles): for the round
        objects here, a centre the camera's one-sided view biases less than their mean."""
        low, high = np.percentile(self.points, [2, 98], axis=0)
        return (low + high) / 2


def backproject(view: SceneView, mask: np.ndarray) -> np.ndarray:
    """World points ``(N, 3)`` of the masked pixels with a finite depth."""
    rows, cols = np.nonzero(mask & np.isfinite(view.depth) & (view.depth > 0))
    z = view.depth[rows, cols]
    K = view.K
    x = (cols + 0.5 - K[0, 2]) * z / K[0, 0]
    y = (rows + 0.5 - K[1, 2]) * z / K[1, 1]
    camera = np.stack([x, y, z, np.ones_like(z)], axis=1)
    return (camera @ view.T_world_camera.T)[:, :3]


def nearest_colour(rgb: np.ndarray) -> str:
    """The palette colour of an RGB (0-255) by hue, or by brightness for a grey.

    Shading scales a surface's brightness and leaves its hue: a pixel of low saturation is
    one of the palette's greys (white when its value is above ``_GREY_VALUE``, else black),
    any other the chromatic palette colour of the nearest hue.
    """
    hue, saturation, value = _hsv(np.asarray(rgb, float) / 255.0)
    if saturation < _GREY_SATURATION:
        return "white" if value > _GREY_VALUE else "black"
    best, best_gap = "", np.inf
    for name, rgba in COLOURS.items():
        ref_hue, ref_saturation, _ = _hsv(np.asarray(rgba[:3]))
        if ref_saturation < _GREY_SATURATION:
            continue
        gap = abs((hue - ref_hue + 0.5) % 1.0 - 0.5)
        if gap < best_gap:
            best, best_gap = name, gap
    return best


_GREY_SATURATION = 0.25
_GREY_VALUE = 0.3


def _hsv(rgb: np.ndarray) -> tuple[float, float, float]:
    """Hue (0-1), saturation and value of an RGB in [0, 1]."""
    import colorsys

    return colorsys.rgb_to_hsv(*np.clip(rgb, 0.0, 1.0))


def detect(view: SceneView, kinds: dict[str, str], min_pixels: int = 30) -> list[Detection]:
    """The objects the camera sees: one :class:`Detection` per mask of ``min_pixels`` or more.

    Args:
        view: a render of the scene camera (``task.scene_rgbd``).
        kinds: the segmentation stand-in's class label of each segment to detect (the
            task's objects to place: ``{o.name: o.kind for o in task.objects}``).
        min_pixels: smaller masks are too little of an object to plan a grasp on.
    """
    out = []
    for segment, kind in kinds.items():
        mask = view.masks[segment]
        pixels = int(mask.sum())
        if pixels < min_pixels:
            continue
        points = backproject(view, binary_erosion(mask))
        if len(points) < min_pixels:
            continue
        colour = nearest_colour(np.median(view.rgb[mask], axis=0))
        out.append(Detection(f"{colour} {kind}", kind, colour, points, pixels, segment))
    return out
