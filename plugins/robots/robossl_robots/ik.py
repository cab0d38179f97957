"""Inverse kinematics of a robot: a batch of goal poses -> the best configurations per goal.

:func:`inverse_kinematics` is the one IK entry point that needs no learned model: random
restarts of the batched local solver (:func:`~robossl_robots.local_solver.solve_restarts`,
float32) from uniform seeds, or from seeds a caller brings (GGIK's samples), scored and sorted
in float64 by the pose error ``|Log(T^-1 T_goal)|`` (:func:`select_best`). The chapters that
move a Panda (PvP, PhotoBot) and GGIK's ``solve(refine=True)`` all go through it, so one seed
gives one answer wherever it is asked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from robossl.errors import ConfigError
from robossl.validation import NonNegativeInt, PositiveInt, validated
from robossl_robots import kinematics as kin
from robossl_robots.local_solver import WAVES, solve_restarts
from robossl_robots.robots import Robot

__all__ = ["Solutions", "as_goals", "inverse_kinematics", "score", "select_best"]


@dataclass(frozen=True)
class Solutions:
    """IK solutions per goal, best first.

    Attributes:
        q: ``(G, M, dof)`` joint angles, sorted by pose error.
        pos_err: ``(G, M)`` position error in metres.
        rot_err: ``(G, M)`` rotation error in radians.
        pose_err: ``(G, M)`` the sort key ``|Log(T^-1 T_goal)|``.
    """

    q: torch.Tensor
    pos_err: torch.Tensor
    rot_err: torch.Tensor
    pose_err: torch.Tensor


def score(robot: Robot, q: torch.Tensor, goals: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Position, rotation and se(3) errors of configurations ``q (G, S, dof)`` to ``goals``."""
    T = robot.fk(q)
    goal = goals[:, None].to(T.dtype)
    pos_err, rot_err = kin.pose_error(T, goal)
    pose_err = kin.se3_log(kin.rigid_inverse(T) @ goal).norm(dim=-1)
    return pos_err, rot_err, pose_err


def select_best(robot: Robot, q: torch.Tensor, goals: torch.Tensor, keep: int) -> Solutions:
    """The ``keep`` configurations of lowest pose error per goal (GGIK's ``selectSol``)."""
    pos_err, rot_err, pose_err = score(robot, q, goals)
    order = pose_err.argsort(dim=-1)[:, :keep]

    def take(t: torch.Tensor) -> torch.Tensor:
        idx = order if t.dim() == 2 else order[..., None].expand(*order.shape, t.shape[-1])
        return torch.gather(t, 1, idx)

    return Solutions(take(q), take(pos_err), take(rot_err), take(pose_err))


def as_goals(goals) -> torch.Tensor:
    """``(G, 4, 4)`` float64 rigid transforms from one pose or a batch, or a ConfigError."""
    try:
        goals = torch.as_tensor(goals, dtype=torch.float64)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ConfigError(
            f"goals must be end-effector poses: a (G, 4, 4) or (4, 4) tensor or nested list of "
            f"homogeneous transforms (e.g. `robot.fk(q)`), got {type(goals).__name__} "
            f"{str(goals)[:40]!r} ({exc})."
        ) from None
    if goals.shape == (4, 4):
        goals = goals[None]
    if goals.dim() != 3:
        raise ConfigError(f"goals must have shape (G, 4, 4), got {tuple(goals.shape)}")
    kin.check_poses(goals, "goals")
    return goals


@validated
def inverse_kinematics(
    robot: Robot,
    goals,
    keep: PositiveInt = 16,
    *,
    seeds: torch.Tensor | None = None,
    iters: NonNegativeInt = 100,
    stop: Literal["each", "any"] = "each",
    generator: torch.Generator | None = None,
) -> Solutions:
    """``keep`` configurations per goal pose, best first, from random restarts of the local solver.

    Args:
        robot: the manipulator.
        goals: ``(G, 4, 4)`` (or one ``(4, 4)``) end-effector poses in the robot's base frame.
        keep: configurations returned per goal.
        seeds: ``(G, S, dof)`` configurations tried before the random waves (S >= ``keep``),
            e.g. a generative model's samples; None: random seeds only.
        iters: most local-solver iterations per seed (caps each wave of
            :data:`~robossl_robots.local_solver.WAVES`).
        stop: ``"each"``: a goal stops once all ``keep`` configurations converged (several
            solutions, e.g. to pick a collision-free one); ``"any"``: at its first converged one.
        generator: torch generator of the random seeds (the same generator state, the same
            answer).

    Returns:
        :class:`Solutions` with ``q (G, keep, dof)`` sorted by pose error; an unreachable goal
        gives its best effort and its errors, no exception.

    Raises:
        ConfigError: goals that are not rigid transforms, or seeds of the wrong shape.
    """
    goals = as_goals(goals)
    waves = tuple((n, min(it, iters)) for n, it in WAVES)
    q = solve_restarts(
        robot,
        goals.to(torch.float32),
        None if seeds is None else seeds.to(torch.float32),
        waves,
        keep=keep,
        solutions=1 if stop == "any" else keep,
        generator=generator,
        goals_checked=True,
    ).q
    return select_best(robot, q.double(), goals, keep)
