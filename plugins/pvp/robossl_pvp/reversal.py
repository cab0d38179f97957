"""From the dense retrieval to the place actions (section 5.3.1, eqs 5.2-5.5).

The retrieval is recorded at 120 Hz; these resample it at the policy's rate by nearest time
(5.2), turn the reversed poses (5.3) into relative moves (5.4) and append the release steps
(5.5). Pure functions of poses, shared by the PvP cycle and the kinesthetic teacher.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from robossl_pvp.noise import pose_to_command

__all__ = ["place_actions", "relative_actions", "resample_nearest"]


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
