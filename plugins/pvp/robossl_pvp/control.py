"""Cartesian impedance (operational-space) control of the Panda's grip site.

The law (REFERENCE.md, chapter 5; Khatib's operational-space formulation):

    e      = [p* - p,  rotvec(q* q^-1)]                  error twist, world frame
    Lambda = (J M^-1 J^T)^-1                             task-space inertia
    tau    = J^T Lambda (Kp e - Kd J qdot) + N^T M (Kn (q0 - q) - Dn qdot) + qfrc_bias

with ``J`` the grip site's 6 x 7 Jacobian (``mj_jacSite``), ``M`` the arm's joint inertia,
``N = I - J^+ J`` the dynamically consistent nullspace projector (``J^+ = M^-1 J^T Lambda``)
and damping ``Kd = 2 zeta sqrt(Kp)`` per axis. Because the gains act through ``Lambda`` they
are accelerations per unit error (1/s^2): the arm behaves like a critically damped
mass-spring of natural frequency ``sqrt(Kp)`` whatever it carries, and its physical
stiffness, the force it returns per metre of error, is ``Lambda Kp``.

Stiffness is settable per phase (:class:`Stiffness`): :data:`STIFF` for free motion,
:data:`COMPLIANT` while the gripper closes on an object (CCG: the arm yields to the contact
constraints instead of pushing the object against them), :data:`ROTATION_COMPLIANT` for
retrieval (the wrist follows the object's rotation out of its slot).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

__all__ = [
    "COMPLIANT",
    "ROTATION_COMPLIANT",
    "STIFF",
    "ImpedanceController",
    "Stiffness",
    "interpolate_pose",
    "min_jerk",
    "pose_error",
]


@dataclasses.dataclass(frozen=True)
class Stiffness:
    """Gains of the impedance law, in 1/s^2 (accelerations per metre or radian of error).

    Attributes:
        translational: ``Kp`` of the three translations.
        rotational: ``Kp`` of the three rotations (0: the wrist is free, only damped).
        damping_ratio: ``zeta`` of ``Kd = 2 zeta sqrt(Kp)``.
        nullspace: ``Kn`` of the posture term pulling the arm towards its home posture
            inside the task's nullspace.
        min_damping: a floor on ``Kd`` (1/s), so a zero stiffness still dissipates.
    """

    translational: float = 900.0
    rotational: float = 600.0
    damping_ratio: float = 1.0
    nullspace: float = 25.0
    min_damping: float = 2.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"Stiffness.{field.name} must be finite and >= 0, got {value}")

    @property
    def kp(self) -> np.ndarray:
        """The six task-space gains (translations, then rotations)."""
        return np.repeat([self.translational, self.rotational], 3)

    @property
    def kd(self) -> np.ndarray:
        """The six task-space damping gains ``2 zeta sqrt(Kp)``, floored at ``min_damping``."""
        return np.maximum(2 * self.damping_ratio * np.sqrt(self.kp), self.min_damping)


#: Free-space motion: tracks a pose to a millimetre.
STIFF = Stiffness()
#: Compliant control for grasping (CCG): minimal stiffness while the fingers close.
COMPLIANT = Stiffness(translational=15.0, rotational=5.0, nullspace=5.0)
#: Retrieval under rotational compliance: stiff translations, a free (damped) wrist.
ROTATION_COMPLIANT = Stiffness(rotational=0.0)


def pose_error(target: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Error twist ``[dp, dtheta]`` (world frame) taking ``pose`` to ``target``, both (4, 4)."""
    twist = np.empty(6)
    twist[:3] = target[:3, 3] - pose[:3, 3]
    twist[3:] = _quat_error(_quat(target[:3, :3]), _quat(pose[:3, :3]))
    return twist


def interpolate_pose(start: np.ndarray, goal: np.ndarray, s: float) -> np.ndarray:
    """Pose a fraction ``s`` in [0, 1] of the way: position lerp, rotation slerp."""
    pose = np.eye(4)
    pose[:3, 3] = (1 - s) * start[:3, 3] + s * goal[:3, 3]
    q0, q1 = _quat(start[:3, :3]), _quat(goal[:3, :3])
    if q0 @ q1 < 0:
        q1 = -q1
    angle = np.arccos(np.clip(q0 @ q1, -1.0, 1.0))
    if angle < 1e-9:
        q = q1
    else:
        q = (np.sin((1 - s) * angle) * q0 + np.sin(s * angle) * q1) / np.sin(angle)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, q / np.linalg.norm(q))
    pose[:3, :3] = mat.reshape(3, 3)
    return pose


def min_jerk(s: float) -> float:
    """Minimum-jerk time scaling of ``s`` in [0, 1]: zero velocity and acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


class ImpedanceController:
    """Joint torques for the Panda from a target grip-site pose and a :class:`Stiffness`.

    Indices come from :class:`robossl_pvp.entities.Panda` after compilation; everything is
    read from and written to ``physics.data`` (no bindings, see :mod:`robossl_pvp.tasks`).
    """

    def __init__(self, panda, home_qpos: np.ndarray):
        self._panda = panda
        self._home = np.asarray(home_qpos, dtype=np.float64)

    def after_compile(self, physics) -> None:
        """Allocate the work arrays for this model."""
        nv = physics.model.nv
        self._jac = np.zeros((6, nv))
        self._mass = np.zeros((nv, nv))
        self._dofs = self._panda.dof_index
        self._qpos = self._panda.qpos_index

    def site_pose(self, physics) -> np.ndarray:
        """The grip site's pose in the world, (4, 4)."""
        data, site = physics.data, self._panda.grip_site_id
        pose = np.eye(4)
        pose[:3, :3] = data.site_xmat[site].reshape(3, 3)
        pose[:3, 3] = data.site_xpos[site]
        return pose

    def torques(self, physics, target: np.ndarray, stiffness: Stiffness) -> np.ndarray:
        """The impedance law's seven joint torques at the current state."""
        model, data = physics.model.ptr, physics.data.ptr
        jac = self._jac
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], self._panda.grip_site_id)
        mujoco.mj_fullM(model, data, self._mass)
        j = jac[:, self._dofs]
        mass = self._mass[np.ix_(self._dofs, self._dofs)]
        qvel = data.qvel[self._dofs]
        mass_inv_jt = np.linalg.solve(mass, j.T)
        lam = np.linalg.pinv(j @ mass_inv_jt, rcond=1e-4)
        error = pose_error(target, self.site_pose(physics))
        task = j.T @ (lam @ (stiffness.kp * error - stiffness.kd * (j @ qvel)))
        posture = stiffness.nullspace * (self._home - data.qpos[self._qpos])
        posture -= 2 * np.sqrt(stiffness.nullspace) * qvel
        projector = np.eye(7) - j.T @ (lam @ mass_inv_jt.T)  # N^T = I - J^T Jbar^T
        return task + projector @ (mass @ posture) + data.qfrc_bias[self._dofs]

    def apply(self, physics, target: np.ndarray, stiffness: Stiffness) -> None:
        """Write the law's torques into the arm's motors."""
        self._panda.command_torques(physics, self.torques(physics, target, stiffness))


def _quat(rotation: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rotation, dtype=np.float64).ravel())
    return q


def _quat_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector of ``target * current^-1`` (world frame), the shorter way round."""
    w1, v1 = target[0], target[1:]
    w0, v0 = current[0], -current[1:]
    w = w1 * w0 - v1 @ v0
    v = w1 * v0 + w0 * v1 + np.cross(v1, v0)
    if w < 0:
        w, v = -w, -v
    norm = np.linalg.norm(v)
    if norm < 1e-12:
        return 2 * v
    return 2 * np.arctan2(norm, w) * v / norm
