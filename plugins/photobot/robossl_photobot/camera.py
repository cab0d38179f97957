"""Pinhole camera geometry in OpenCV's convention, and its link to MuJoCo's cameras.

Everything downstream (PnP, correspondences, evaluation) speaks OpenCV: camera x right, y
down, z forward, pixel ``(u, v)`` with the centre of the top-left pixel at ``(0, 0)``. MuJoCo
cameras look along their -z with y up, and MuJoCo renders a symmetric frustum whose vertical
field of view is ``fovy``, with square pixels. So the intrinsics follow from ``fovy`` and the
image size alone (:func:`intrinsics`), and the two camera frames differ by a rotation of pi
about x (:data:`MUJOCO_TO_OPENCV`). Depth here is the z coordinate in the camera frame
(what MuJoCo's depth render gives, in metres), not the distance along the ray.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MUJOCO_TO_OPENCV",
    "back_project",
    "intrinsics",
    "look_at",
    "mujoco_from_opencv",
    "opencv_from_mujoco",
    "pose_error",
    "project",
    "sample_depth",
]

#: ``T_mujoco_opencv``: the OpenCV camera frame in MuJoCo's camera frame (flip y and z).
#: It is its own inverse, so it also maps OpenCV to MuJoCo.
MUJOCO_TO_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])


def intrinsics(fovy_deg: float, height: int, width: int) -> np.ndarray:
    """``K (3, 3)`` of a MuJoCo camera with vertical field of view ``fovy_deg``.

    The focal length puts the frustum's top and bottom planes at the image's outer pixel
    edges (``v = -0.5`` and ``v = height - 0.5``); the principal point is the image centre in
    pixel-centre coordinates, ``((width - 1) / 2, (height - 1) / 2)``.
    """
    focal = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    return np.array(
        [[focal, 0.0, (width - 1) / 2], [0.0, focal, (height - 1) / 2], [0.0, 0.0, 1.0]]
    )


def opencv_from_mujoco(T_world_mujoco: np.ndarray) -> np.ndarray:
    """World pose of the OpenCV camera frame from the world pose of a MuJoCo camera."""
    return np.asarray(T_world_mujoco, float) @ MUJOCO_TO_OPENCV


def mujoco_from_opencv(T_world_camera: np.ndarray) -> np.ndarray:
    """World pose of the MuJoCo camera frame from the world pose of an OpenCV camera."""
    return np.asarray(T_world_camera, float) @ MUJOCO_TO_OPENCV


def project(points: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray):
    """Project world points ``(N, 3)`` into the image.

    Returns:
        ``(uv (N, 2), z (N,))``: pixel coordinates and depths; points behind the camera
        (``z <= 0``) get NaN pixels.
    """
    points = np.atleast_2d(np.asarray(points, float))
    T_camera_world = np.linalg.inv(T_world_camera)
    cam = points @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (cam @ np.asarray(K, float).T)[:, :2] / z[:, None]
    uv[z <= 0] = np.nan
    return uv, z


def back_project(
    points: np.ndarray, z: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray
) -> np.ndarray:
    """World points ``(N, 3)`` seen at pixels ``points (N, 2)`` with depths ``z (N,)``.

    Pixels without depth (``z <= 0`` or NaN, e.g. nothing was hit) give NaN rows, so a caller
    can drop them without the pixel indices shifting.
    """
    uv = np.atleast_2d(np.asarray(points, float))
    z = np.asarray(z, float).reshape(-1)
    rays = np.linalg.solve(np.asarray(K, float), np.c_[uv, np.ones(len(uv))].T).T
    cam = rays * z[:, None]
    world = cam @ np.asarray(T_world_camera, float)[:3, :3].T + T_world_camera[:3, 3]
    world[~(z > 0)] = np.nan
    return world


def sample_depth(depth: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Depth ``(N,)`` at the pixels nearest to ``points (N, 2)``; 0 outside the image."""
    uv = np.rint(np.atleast_2d(np.asarray(points, float))).astype(int)
    height, width = depth.shape
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
    out = np.zeros(len(uv), np.float64)
    out[inside] = depth[uv[inside, 1], uv[inside, 0]]
    return out


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_camera`` (OpenCV) of a camera at ``eye`` looking at ``target``, image
    rows running down along ``-up``; ``up`` must not be parallel to the viewing direction."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    norm = np.linalg.norm(right)
    if norm < 1e-9:
        raise ValueError("look_at: `up` is parallel to the viewing direction")
    right /= norm
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, :3] = np.stack([right, down, forward], axis=1)
    T[:3, 3] = eye
    return T


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """Translation (metres) and rotation angle (degrees) between two poses."""
    T_a, T_b = np.asarray(T_a, float), np.asarray(T_b, float)
    distance = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    cos = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1) / 2
    return distance, float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
