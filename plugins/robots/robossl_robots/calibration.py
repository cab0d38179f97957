"""The fixed transforms between the DH Panda of :mod:`~robossl_robots.robots` and a simulator's.

The DH Panda's poses are its flange in the frame of link 0; a simulator's end effector (a grip
site, a camera) sits in its world. The two differ by a constant transform on each side,
``T_world(q) = base @ FK(q) @ tool``. :func:`calibrate` measures both from the simulator at a
few configurations and refuses to go on when they do not explain every configuration, which is
what would happen if the simulator's joint zeros or link offsets differed from the DH table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from robossl.errors import ConfigError
from robossl_robots import kinematics as kin
from robossl_robots.robots import Robot

__all__ = ["Calibration", "calibrate"]


@dataclass(frozen=True)
class Calibration:
    """``T_world(q) = base @ FK(q) @ tool``: the DH flange frame to a simulator's end effector.

    Attributes:
        base: ``(4, 4)`` pose of the DH base (link 0) in the simulator's world.
        tool: ``(4, 4)`` pose of the simulator's end effector in the DH flange frame.
        residual_m, residual_deg: the largest disagreement with the simulator over the
            calibration configurations (position in metres, rotation angle in degrees).
    """

    base: np.ndarray
    tool: np.ndarray
    residual_m: float
    residual_deg: float

    def world_pose(self, flange: np.ndarray) -> np.ndarray:
        """World end-effector pose of DH flange poses ``(..., 4, 4)``."""
        return self.base @ flange @ self.tool

    def flange_goal(self, world: np.ndarray) -> np.ndarray:
        """The DH flange goal that puts the end effector at world pose ``world``."""
        return np.linalg.inv(self.base) @ world @ np.linalg.inv(self.tool)


def calibrate(
    pose_at: Callable[[np.ndarray], np.ndarray],
    robot: Robot,
    configurations: np.ndarray,
    *,
    base: np.ndarray | None = None,
    tol_m: float = 1e-5,
    tol_deg: float = 4e-3,
) -> Calibration:
    """Measure the constant transforms between the DH model and a simulator, and check them.

    With ``base`` known (the simulator's link 0), the tool is read at the first configuration.
    Without it both are solved in closed form: the base rotation aligns the rotation vectors of
    the relative motions between configurations (Kabsch), the tool rotation is their average,
    and the translations follow by least squares. Either way every configuration is checked.

    Args:
        pose_at: ``q (dof,) -> (4, 4)`` the simulator's world end-effector pose at ``q``.
        robot: the DH model (``robots.get("panda")``).
        configurations: ``(K, dof)`` configurations, K >= 3 and not all about one axis when
            ``base`` is unknown.
        base: the DH base frame's world pose when the simulator knows it.
        tol_m, tol_deg: the largest residual accepted (metres, degrees).

    Raises:
        ConfigError: the transforms are not constant over the configurations.
    """
    q = np.asarray(configurations, float)
    sim = np.stack([pose_at(qi) for qi in q])
    fk = robot.fk(torch.as_tensor(q)).numpy()
    if base is None:
        base, tool = _solve_base_and_tool(fk, sim)
    else:
        tool = np.linalg.inv(base @ fk[0]) @ sim[0]
    predicted = base @ fk @ tool
    residual_m = float(np.max(np.linalg.norm(predicted[:, :3, 3] - sim[:, :3, 3], axis=-1)))
    relative = torch.as_tensor(np.swapaxes(predicted[:, :3, :3], 1, 2) @ sim[:, :3, :3])
    residual_deg = math.degrees(float(kin.rotation_angle(relative).max()))  # exact near 0
    if residual_m > tol_m or residual_deg > tol_deg:
        raise ConfigError(
            f"the simulator's arm does not match the DH {robot.name} up to constant base and "
            f"tool transforms (residual {residual_m * 1e3:.4f} mm, {residual_deg:.2e} deg; "
            f"accepted {tol_m * 1e3:.4f} mm, {tol_deg:.1e} deg); its joint zeros or link "
            "offsets differ from the DH table"
        )
    return Calibration(base, tool, residual_m, residual_deg)


def _solve_base_and_tool(fk: np.ndarray, sim: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base and tool from FK and simulator poses ``(K, 4, 4)`` alone (closed form)."""
    # R_sim_i R_sim_j^T = R_B (R_fk_i R_fk_j^T) R_B^T: align the rotation vectors of the
    # relative motions (Kabsch); then R_G = R_fk^T R_B^T R_sim, averaged over configurations.
    pairs = [(i, j) for i in range(len(fk)) for j in range(i + 1, len(fk))]
    a = np.stack([_rotvec(fk[i, :3, :3] @ fk[j, :3, :3].T) for i, j in pairs])
    b = np.stack([_rotvec(sim[i, :3, :3] @ sim[j, :3, :3].T) for i, j in pairs])
    rot_base = _kabsch(a, b)
    rot_tool = (
        Rotation.from_matrix(
            np.stack([f[:3, :3].T @ rot_base.T @ s[:3, :3] for f, s in zip(fk, sim, strict=True)])
        )
        .mean()
        .as_matrix()
    )
    # p_sim = R_B (R_fk p_G + p_fk) + p_B: linear in (p_B, p_G)
    lhs = np.concatenate([np.hstack([np.eye(3), rot_base @ f[:3, :3]]) for f in fk])
    rhs = np.concatenate([s[:3, 3] - rot_base @ f[:3, 3] for f, s in zip(fk, sim, strict=True)])
    solution = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    return _pose(rot_base, solution[:3]), _pose(rot_tool, solution[3:])


def _rotvec(rot: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(rot).as_rotvec()


def _kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation R minimising ``sum |R a_k - b_k|^2``."""
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _pose(rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot, t
    return out
