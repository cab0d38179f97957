"""Collision-free transfer motions: IK goals from chapter 4's GGIK, RRTConnect in joint space.

Section 5.3.1 moves the arm between the viewing pose and the pregrasp pose; here that is a
joint-space path planned with OMPL (RRTConnect, shortcut-simplified, interpolated densely
enough for the impedance controller to track), whose goal configuration comes from
``robossl_ggik.solve`` (its batched local solver from random restarts) — a declared dependency,
the chapter-4 plugin's public entry point.

GGIK's Panda is the DH model: its poses are the flange in the frame of link 0. The
simulator's end effector is the gripper's grip site in the world. The two differ by a fixed
transform on each side, ``T_grip(q) = B · FK(q) · G``; :func:`calibrate` measures ``B`` and
``G`` from the simulator at a few configurations (closed form: the rotations from the
relative motions between configurations, then the translations by least squares) and
refuses to go on when they do not explain every configuration to a micrometre, which is
what would happen if the simulator's joint zeros differed from the DH model's.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from robossl.errors import ConfigError

__all__ = [
    "Calibration",
    "IKFailed",
    "JointPlanner",
    "MotionFailure",
    "PlanningFailed",
    "calibrate",
    "solve_ik",
]


class MotionFailure(ConfigError):
    """A pose the arm cannot reach or a motion that cannot be planned; ``cause`` names it."""

    cause = "motion_failed"


class IKFailed(MotionFailure):
    """No collision-free joint configuration reaches the target pose."""

    cause = "ik_failed"


class PlanningFailed(MotionFailure):
    """RRTConnect found no collision-free path in its time budget."""

    cause = "planning_failed"


@dataclass(frozen=True)
class Calibration:
    """``T_grip(q) = base @ FK(q) @ tool``: GGIK's flange frame to the simulator's grip site.

    Attributes:
        base: ``(4, 4)`` pose of GGIK's base (link 0) in the simulator's world.
        tool: ``(4, 4)`` pose of the grip site in GGIK's flange frame.
        residual: the largest position error (metres) over the calibration configurations.
    """

    base: np.ndarray
    tool: np.ndarray
    residual: float

    def grip_pose(self, flange: np.ndarray) -> np.ndarray:
        """World grip-site pose of a GGIK flange pose (``(..., 4, 4)``)."""
        return self.base @ flange @ self.tool

    def flange_goal(self, grip: np.ndarray) -> np.ndarray:
        """GGIK flange goal that puts the grip site at world pose ``grip``."""
        return np.linalg.inv(self.base) @ grip @ np.linalg.inv(self.tool)


def calibrate(
    sim_grip_pose: Callable[[np.ndarray], np.ndarray],
    robot,
    configurations: np.ndarray,
    tol: float = 1e-5,
) -> Calibration:
    """Measure the fixed transforms between GGIK's Panda and the simulator's.

    Args:
        sim_grip_pose: ``q (7,) -> (4, 4)`` the simulator's world grip-site pose at ``q``.
        robot: ``robossl_ggik.robots.get("panda")``.
        configurations: ``(K, 7)``, K >= 3, generic configurations (not all about one axis).
        tol: the largest position residual accepted, metres.

    Raises:
        ConfigError: the transforms are not constant over the configurations.
    """
    q = np.asarray(configurations, float)
    sim = np.stack([sim_grip_pose(qi) for qi in q])
    fk = robot.fk(torch.as_tensor(q)).numpy()
    # R_sim_i R_sim_j^T = R_B (R_fk_i R_fk_j^T) R_B^T: align the rotation vectors of the
    # relative motions (Kabsch); then R_G = R_fk^T R_B^T R_sim, averaged over configurations.
    pairs = [(i, j) for i in range(len(q)) for j in range(i + 1, len(q))]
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
    base, tool = _pose(rot_base, solution[:3]), _pose(rot_tool, solution[3:])
    predicted = base @ fk @ tool
    residual = float(np.max(np.linalg.norm(predicted[:, :3, 3] - sim[:, :3, 3], axis=-1)))
    rot_residual = float(np.max(np.linalg.norm(predicted[:, :3, :3] - sim[:, :3, :3], axis=(1, 2))))
    if residual > tol or rot_residual > 1e-4:
        raise ConfigError(
            f"the simulator's Panda does not match GGIK's DH Panda up to fixed base and tool "
            f"transforms (residual {residual * 1e3:.3f} mm, rotation {rot_residual:.2e}); its "
            "joint zeros or link lengths differ"
        )
    return Calibration(base, tool, residual)


def solve_ik(
    robot,
    calibration: Calibration,
    grip_pose: np.ndarray,
    near: np.ndarray,
    in_collision: Callable[[np.ndarray], bool],
    seed: int = 0,
    pos_tol: float = 1e-3,
    rot_tol: float = 1e-2,
) -> np.ndarray:
    """A collision-free configuration putting the grip site at ``grip_pose``, closest to
    ``near`` (so the transfer motion stays short) among 16 refined IK solutions
    (``robossl_ggik.solve``: random-seed restarts of its batched local solver).

    Raises:
        IKFailed: no solution within ``pos_tol`` metres / ``rot_tol`` radians, inside the
            joint limits and free of collisions.
    """
    import robossl_ggik

    goal = calibration.flange_goal(np.asarray(grip_pose, float))
    generator = torch.Generator().manual_seed(seed)
    solutions = robossl_ggik.solve(robot, goal, keep=16, refine=True, generator=generator)
    q = solutions.q[0]
    ok = (solutions.pos_err[0] < pos_tol) & (solutions.rot_err[0] < rot_tol)
    ok &= robot.within_limits(q)
    candidates = q[ok].numpy()
    order = np.argsort(np.linalg.norm(candidates - near, axis=1))
    for qi in candidates[order]:
        if not in_collision(qi):
            return qi
    raise IKFailed(
        f"no collision-free IK solution reaches the grip-site pose at "
        f"{np.round(grip_pose[:3, 3], 3).tolist()} ({int(ok.sum())} of {len(q)} GGIK "
        "solutions within tolerance, all in collision or none reaching it)"
    )


class JointPlanner:
    """RRTConnect in the arm's joint space with a plain Python validity function.

    Args:
        lower, upper: joint limits ``(7,)``.
        in_collision: ``q -> bool``; the planner's only view of the scene.
        time_limit: seconds RRTConnect may search.
        resolution: collision-checking step as a fraction of the space's extent (for the
            Panda's 7-D box, 0.005 is 0.06 rad); the returned waypoints are that far apart
            at most, close enough for the impedance controller to track.
    """

    def __init__(
        self,
        lower: Sequence[float],
        upper: Sequence[float],
        in_collision: Callable[[np.ndarray], bool],
        time_limit: float = 2.0,
        resolution: float = 0.005,
    ):
        from ompl import base as ob
        from ompl import util as ou

        ou.setLogLevel(ou.LOG_WARN)
        self.dof = len(lower)
        self.space = ob.RealVectorStateSpace(self.dof)
        bounds = ob.RealVectorBounds(self.dof)
        for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        self.space.setBounds(bounds)
        self.in_collision = in_collision
        self.time_limit, self.resolution = time_limit, resolution

    def plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """``(K, 7)`` waypoints from ``start`` to ``goal`` (both included), collision-free.

        Raises:
            PlanningFailed: no exact solution within the time limit, or an invalid end.
        """
        from ompl import geometric as og

        for name, q in (("start", start), ("goal", goal)):
            if self.in_collision(np.asarray(q, float)):
                raise PlanningFailed(f"the {name} configuration of the transfer is in collision")
        setup = og.SimpleSetup(self.space)
        setup.setStateValidityChecker(self._valid)
        setup.getSpaceInformation().setStateValidityCheckingResolution(self.resolution)
        setup.setStartAndGoalStates(self._state(start), self._state(goal))
        setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
        status = setup.solve(self.time_limit)
        if not setup.haveExactSolutionPath():
            raise PlanningFailed(f"RRTConnect found no path in {self.time_limit} s ({status})")
        setup.simplifySolution()
        path = setup.getSolutionPath()
        path.interpolate()  # states at the validity-checking resolution
        states = [path.getState(i) for i in range(path.getStateCount())]
        return np.array([[s[j] for j in range(self.dof)] for s in states])

    def _valid(self, state) -> bool:
        return not self.in_collision(np.array([state[j] for j in range(self.dof)]))

    def _state(self, q: np.ndarray):
        state = self.space.allocState()
        for j in range(self.dof):
            state[j] = float(q[j])
        return state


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
