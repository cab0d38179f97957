"""The scene RGB-D camera's render: colour, depth, intrinsics, pose and per-object masks.

The masks come from MuJoCo's segmentation render: the simulator's stand-in for the
dissertation's open-vocabulary detector and segmenter (Grounding-DINO + SAM, section 5.3.1),
which give the pixels of each named object. Everything else a planner gets from the camera
is what a real RGB-D camera gives.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

__all__ = ["SceneView", "render_scene"]


class SceneView(NamedTuple):
    """One render of the scene camera (OpenCV camera convention: x right, y down, z ahead).

    ``masks`` maps every object's name to its ``(H, W)`` bool segmentation mask (the
    segmentation render, our stand-in for Grounding-DINO + SAM).
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    masks: dict[str, np.ndarray]


def render_scene(
    physics, camera: int, object_geoms: dict[str, np.ndarray], height: int, width: int
) -> SceneView:
    """Render camera ``camera``; ``object_geoms`` maps each object's name to its geom ids."""
    rgb = physics.render(height, width, camera_id=camera)
    depth = physics.render(height, width, camera_id=camera, depth=True)
    ids = physics.render(height, width, camera_id=camera, segmentation=True)
    geom_of = np.where(ids[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[..., 0], -1)
    masks = {name: np.isin(geom_of, geoms) for name, geoms in object_geoms.items()}
    fovy = np.deg2rad(physics.model.cam_fovy[camera])
    focal = height / 2 / np.tan(fovy / 2)
    K = np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1.0]])
    pose = np.eye(4)
    pose[:3, :3] = physics.data.cam_xmat[camera].reshape(3, 3) @ np.diag([1.0, -1, -1])
    pose[:3, 3] = physics.data.cam_xpos[camera]
    return SceneView(rgb, depth, K, pose, masks)
