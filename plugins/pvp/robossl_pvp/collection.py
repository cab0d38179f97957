"""The PvP collection cycle (section 5.3.1): grasp, retrieve, reverse, roll out; eqs 5.1-5.5.

One call of :func:`collect_episode` is one cycle on a task whose objects stand in their
goals: view the scene, plan grasps on the language target, pick one at random, approach
through a pregrasp pose, close the gripper under compliant control (CCG), check the contact
area and regrasp deeper when it is small (TR), retrieve under rotational compliance through
the pregrasp to a clearance pose sampled around a fixed pose, recording the end-effector
pose at 120 Hz (eq 5.1). The dense retrieval is resampled at the policy's 5 Hz by nearest
time (5.2), reversed (5.3) and turned into relative actions (5.4); the robot then plays
those actions from the clearance pose back into the goal through ``env.step``, recording the
wrist frames, and opens the gripper for N steps (5.5). Every failure is detected on the
simulator state and returned as its cause; the caller discards the episode and goes on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from robossl_pvp.noise import pose_to_command

__all__ = [
    "interpolate_poses",
    "place_actions",
    "relative_actions",
    "resample_nearest",
]


# -- eqs 5.2-5.5: from the dense retrieval to place actions ---------------------------------
def resample_nearest(times: Sequence[float], poses: Sequence[np.ndarray], dt: float) -> list:
    """Eq 5.2: ``M̄ + 1`` poses ``dt`` apart, each the dense pose nearest in time.

    ``M̄ = ceil((t_M - t_0) / dt)``; sample ``k`` is the pose whose time is nearest to
    ``t_0 + k dt`` (the earlier one on a tie), so the last sample is ``T_M``.
    """
    times = np.asarray(times, float)
    if len(times) != len(poses) or len(times) == 0:
        raise ValueError(f"{len(times)} times for {len(poses)} poses")
    if np.any(np.diff(times) < 0):
        raise ValueError("retrieval times must not decrease")
    steps = math.ceil((times[-1] - times[0]) / dt - 1e-9)
    grid = times[0] + dt * np.arange(steps + 1)
    after = np.minimum(np.searchsorted(times, grid), len(times) - 1)
    before = np.maximum(after - 1, 0)
    nearest = np.where(grid - times[before] <= np.abs(times[after] - grid), before, after)
    return [np.asarray(poses[i], float) for i in nearest]


def relative_actions(place_poses: Sequence[np.ndarray]) -> np.ndarray:
    """Eq 5.4: ``(M̄, 6)`` relative moves ``T̄_{M̄-i}^{-1} T̄_{M̄-i-1}`` along the place poses.

    ``place_poses`` is the reversed resampled retrieval (eq 5.3), clearance pose first; each
    row is the translation (in the current end-effector frame) and rotation vector.
    """
    pairs = zip(place_poses[:-1], place_poses[1:], strict=True)
    return np.array([pose_to_command(np.linalg.inv(a) @ b) for a, b in pairs]).reshape(-1, 6)


def place_actions(moves: np.ndarray, num_open: int = 5) -> np.ndarray:
    """Eq 5.5's actions: each move with the gripper closed (1), then ``num_open`` steps that
    hold the pose (identity move) and open the gripper (0); ``(M̄ + N, 7)`` float32."""
    closed = np.hstack([moves, np.ones((len(moves), 1))])
    release = np.zeros((num_open, 7))
    return np.vstack([closed, release]).astype(np.float32)


def interpolate_poses(start: np.ndarray, goal: np.ndarray, num: int) -> list[np.ndarray]:
    """``num`` poses from just after ``start`` to ``goal``: linear in position, slerp in
    rotation (the smooth approach of section 5.3.1 "Grasping")."""
    s = np.linspace(0.0, 1.0, num + 1)[1:]
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]])))
    out = []
    for si, rot in zip(s, slerp(s).as_matrix(), strict=True):
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = (1 - si) * start[:3, 3] + si * goal[:3, 3]
        out.append(pose)
    return out
