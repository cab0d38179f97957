"""``solve``: GGIK's public entry point (sample with a trained model, optionally refine).

The one function behind ``robossl_ggik.solve`` and the evaluators: goals are checked here,
once, then Algorithm 1 (:mod:`~robossl_ggik.sampling`) samples and selects, and with
``refine`` the batched local solver polishes seeds (random ones unless ``seeds="ggik"``:
on a CPU the model's samples cost more than they save) and restarts the goals they miss.
Without ``model`` or ``checkpoint`` the shipped model of the robot is used
(:mod:`~robossl_ggik.checkpoints`).
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Literal

import torch

from robossl.errors import ConfigError
from robossl.validation import NonNegativeInt, PositiveInt, validated
from robossl_ggik.checkpoints import load_model, shipped_checkpoint
from robossl_ggik.sampling import check_keep, check_model, sample_solutions
from robossl_robots import robots as robots_mod
from robossl_robots.ik import Solutions, as_goals, inverse_kinematics

if TYPE_CHECKING:  # the networks (and Lightning) load only where a model is used
    from robossl_ggik.model import GGIK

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
    chunk_edges: PositiveInt | None = None,
    seeds: Literal["random", "ggik"] = "random",
    stop: Literal["each", "any"] = "each",
) -> Solutions:
    """Solve IK for a batch of goal poses with GGIK (Algorithm 1), optionally refined.

    Without ``refine`` the answer is the model's samples. With it the batched local solver
    (:mod:`~robossl_robots.local_solver`, float32; the returned errors are float64) refines
    seeds with random restarts in waves (:func:`~robossl_robots.local_solver.solve_restarts`)
    until a goal has as many converged configurations as ``stop`` asks for. The seeds are
    uniform random by default: on a CPU, 4 samples per goal from the shipped Panda model cost
    8.2 ms of CPU per goal against 0.12 ms for the whole random-seed refine, and they solve
    70 % of goals within 12 iterations against 66 % for 4 random seeds
    (plugins/ggik/docs/benchmarks/local_solver.md), so sampling only slows the refine down;
    ``seeds="ggik"`` starts from the model's samples all the same.

    Args:
        robot: a :class:`~robossl_robots.robots.Robot` or a robot name (``"panda"``).
        goals: ``(G, 4, 4)`` (or one ``(4, 4)``) homogeneous end-effector poses.
        num_samples: ``N``, samples drawn per goal (with ``refine``: only for ``seeds="ggik"``).
        keep: ``M``, the best samples (or refined configurations) returned per goal.
        refine: polish with the batched local solver.
        checkpoint: a checkpoint path; default: the shipped model for this robot (not
            sampled when ``refine`` starts from random seeds).
        model: a GGIK model to sample from instead of a checkpoint (an evaluator's); like
            ``checkpoint``, unused when ``refine`` starts from random seeds: pass
            ``seeds="ggik"`` to refine its samples.
        refine_iters: most local-solver iterations per seed when ``refine`` is set.
        generator: torch generator for reproducible samples and seeds.
        max_graphs: graphs per decoder pass (memory bound); None: all goals in one pass.
        chunk_edges: node pairs the decoder takes at once within a pass (speed); None: on a
            CPU the chunk this machine measured fastest for the network's width (timed on
            the first call, then read from ``~/.cache/robossl/ggik_chunks.json`` or
            ``$ROBOSSL_GGIK_CHUNK_CACHE``), on a GPU every graph at once.
        seeds: where ``refine`` starts: ``"random"`` configurations inside the limits, or the
            ``"ggik"`` model's best ``keep`` of ``num_samples`` samples.
        stop: ``"each"``: a goal stops once all ``keep`` configurations converged (several
            solutions per goal, e.g. to pick a collision-free one; a hard goal may end with
            fewer); ``"any"``: a goal stops at its first converged configuration (the cheapest
            way to one solution per goal; the other ``keep - 1`` are the best of the seeds
            tried).

    Returns:
        :class:`~robossl_robots.ik.Solutions` with ``q (G, keep, dof)`` sorted by pose
        error and ``pos_err``/``rot_err (G, keep)`` in metres/radians. Unreachable goals
        give the best effort and its errors, no exception.

    Raises:
        ConfigError: bad robot, goals, counts or checkpoint, naming the argument.
    """
    robot = _as_robot(robot)
    goals = as_goals(goals)
    check_keep(num_samples, keep)
    if model is not None:
        check_model(model)
        if checkpoint is not None:
            raise ConfigError("give solve() a model or a checkpoint, not both")
    if refine and seeds == "random":
        if checkpoint is not None:
            load_model(checkpoint)  # a bad path is an error even where the model is not used
        return inverse_kinematics(
            robot, goals, keep, iters=refine_iters, stop=stop, generator=generator
        )
    if model is None:
        model = load_model(checkpoint if checkpoint is not None else shipped_checkpoint(robot.name))
    best = sample_solutions(
        model, robot, goals, num_samples, keep, generator, max_graphs, chunk_edges
    )
    if not refine:
        return best
    return inverse_kinematics(
        robot, goals, keep, seeds=best.q, iters=refine_iters, stop=stop, generator=generator
    )


def _as_robot(robot: robots_mod.Robot | str) -> robots_mod.Robot:
    """A robot by name or as given (robossl.validation cannot check a dataclass annotation)."""
    if isinstance(robot, str):
        return robots_mod.get(robot)
    if not isinstance(robot, robots_mod.Robot):
        raise ConfigError(
            "robot must be a robossl_robots.robots.Robot or a robot name, "
            f"got {type(robot).__name__}"
        )
    return robot
