"""``solve``: GGIK's public entry point (sample with a trained model, optionally refine).

The one function behind ``robossl_ggik.solve`` and the evaluators: goals are checked here,
once, then Algorithm 1 (:mod:`~robossl_ggik.sampling`) samples and selects, and with
``refine`` the batched local solver polishes the kept samples. Without ``model`` or
``checkpoint`` the shipped model of the robot is used (:mod:`~robossl_ggik.checkpoints`).
"""

from __future__ import annotations

import os

import torch

from robossl.errors import ConfigError
from robossl.validation import NonNegativeInt, PositiveInt, validated
from robossl_ggik import kinematics as kin
from robossl_ggik import robots as robots_mod
from robossl_ggik.checkpoints import load_model, shipped_checkpoint
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import Solutions, check_keep, sample_solutions, select_best

__all__ = ["solve"]


@validated
def solve(
    robot: robots_mod.Robot | str,
    goals,
    num_samples: PositiveInt = 32,
    keep: PositiveInt = 32,
    refine: bool = False,
    checkpoint: str | os.PathLike[str] | None = None,
    *,
    model: GGIK | None = None,
    refine_iters: NonNegativeInt = 100,
    generator: torch.Generator | None = None,
    max_graphs: PositiveInt | None = None,
) -> Solutions:
    """Solve IK for a batch of goal poses with GGIK (Algorithm 1).

    Args:
        robot: a :class:`~robossl_ggik.robots.Robot` or a robot name (``"panda"``).
        goals: ``(G, 4, 4)`` (or one ``(4, 4)``) homogeneous end-effector poses.
        num_samples: ``N``, samples drawn per goal.
        keep: ``M``, the best samples kept per goal.
        refine: polish the kept samples with the batched local solver.
        checkpoint: a checkpoint path; default: the shipped model for this robot.
        model: a GGIK model to sample from instead of a checkpoint (an evaluator's).
        refine_iters: local-solver iterations when ``refine`` is set.
        generator: torch generator for reproducible samples.
        max_graphs: graphs per decoder pass (memory bound); None: all goals in one pass.

    Returns:
        :class:`~robossl_ggik.sampling.Solutions` with ``q (G, keep, dof)`` sorted by pose
        error and ``pos_err``/``rot_err (G, keep)`` in metres/radians. Unreachable goals
        give the best effort and its errors, no exception.

    Raises:
        ConfigError: bad robot, goals, counts or checkpoint, naming the argument.
    """
    robot = _as_robot(robot)
    goals = _as_goals(goals)
    check_keep(num_samples, keep)
    if model is None:
        model = load_model(checkpoint if checkpoint is not None else shipped_checkpoint(robot.name))
    elif checkpoint is not None:
        raise ConfigError("give solve() a model or a checkpoint, not both")
    best = sample_solutions(model, robot, goals, num_samples, keep, generator, max_graphs)
    if not refine:
        return best
    from robossl_ggik.local_solver import solve_local

    q = solve_local(robot, goals, best.q, iters=refine_iters, goals_checked=True).q
    return select_best(robot, q, goals, keep)


def _as_robot(robot: robots_mod.Robot | str) -> robots_mod.Robot:
    """A robot by name or as given (robossl.validation cannot check a dataclass annotation)."""
    if isinstance(robot, str):
        return robots_mod.get(robot)
    if not isinstance(robot, robots_mod.Robot):
        raise ConfigError(
            f"robot must be a robossl_ggik.robots.Robot or a robot name, got {type(robot).__name__}"
        )
    return robot


def _as_goals(goals) -> torch.Tensor:
    """``(G, 4, 4)`` float64 rigid transforms, or a ConfigError naming ``goals``."""
    goals = torch.as_tensor(goals, dtype=torch.float64)
    if goals.shape == (4, 4):
        goals = goals[None]
    if goals.dim() != 3:
        raise ConfigError(f"goals must have shape (G, 4, 4), got {tuple(goals.shape)}")
    kin.check_poses(goals, "goals")
    return goals
