"""One configuration for an end-effector pose: IK -> joint limits -> collision-free -> nearest.

Both chapters that move a Panda ask the same question (PvP for its pregrasp and grasp poses,
PhotoBot for each camera view): which configuration puts the end effector at this world pose,
inside the limits, clear of the scene and closest to where the arm is, so the move stays short.
:func:`reachable_configuration` answers it: the pose becomes a flange goal through a
:class:`~robossl_robots.calibration.Calibration`, :func:`~robossl_robots.ik.inverse_kinematics`
returns up to ``keep`` solutions, and collisions are checked nearest first, only until one is
clear (a check costs a kinematics and collision pass of the whole scene).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from robossl.validation import NonNegativeFloat, PositiveInt, validated
from robossl_robots.calibration import Calibration
from robossl_robots.ik import inverse_kinematics
from robossl_robots.robots import Robot

__all__ = ["Reach", "reachable_configuration"]


@dataclass(frozen=True)
class Reach:
    """The outcome of :func:`reachable_configuration`.

    Attributes:
        q: the chosen configuration ``(dof,)``, or None when no solution is usable.
        reached: ``q`` puts the end effector at the pose within the tolerances.
        num_reaching: IK solutions within the tolerances and the joint limits.
        num_solutions: IK solutions tried.
    """

    q: np.ndarray | None
    reached: bool
    num_reaching: int
    num_solutions: int


@validated
def reachable_configuration(
    robot: Robot,
    calibration: Calibration,
    pose: np.ndarray,
    near: np.ndarray,
    in_collision: Callable[[np.ndarray], bool],
    *,
    keep: PositiveInt = 16,
    seed: int = 0,
    pos_tol: NonNegativeFloat = 1e-3,
    rot_tol: NonNegativeFloat = 1e-2,
    closest_if_unreached: bool = False,
) -> Reach:
    """The collision-free configuration within the limits that reaches ``pose``, nearest ``near``.

    Args:
        robot: the DH model the calibration was measured for.
        calibration: the model's flange to the simulator's end effector.
        pose: ``(4, 4)`` world pose of the end effector.
        near: ``(dof,)`` the reference (the current joints); the nearest solution wins.
        in_collision: ``q -> bool``, the scene's collision check (e.g.
            :meth:`~robossl_robots.panda.PandaArm.in_collision`).
        keep: IK solutions computed (random-seed restarts of the local solver).
        seed: seed of the IK's random restarts (the same seed, the same solutions).
        pos_tol, rot_tol: how close counts as reaching (metres, radians).
        closest_if_unreached: when no solution reaches the pose, return the collision-free one
            within the limits of lowest pose error (``reached`` False) instead of None.

    Returns:
        A :class:`Reach`; ``q`` is None when nothing usable was found.
    """
    goal = calibration.flange_goal(np.asarray(pose, float))
    generator = torch.Generator().manual_seed(seed)
    solutions = inverse_kinematics(robot, goal, keep, generator=generator)
    q = solutions.q[0].numpy()
    within = robot.within_limits(solutions.q[0]).numpy()
    close = (solutions.pos_err[0].numpy() < pos_tol) & (solutions.rot_err[0].numpy() < rot_tol)
    reaching = np.flatnonzero(within & close)
    distance = np.linalg.norm(q[reaching] - np.asarray(near, float), axis=1)
    for i in reaching[np.argsort(distance, kind="stable")]:
        if not in_collision(q[i]):
            return Reach(q[i], True, len(reaching), len(q))
    if closest_if_unreached:
        for i in np.flatnonzero(within & ~close):  # sorted by pose error: the closest first
            if not in_collision(q[i]):
                return Reach(q[i], False, len(reaching), len(q))
    return Reach(None, False, len(reaching), len(q))
