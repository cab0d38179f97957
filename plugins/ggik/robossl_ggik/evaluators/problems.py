"""The robots and goals the evaluators test on.

Test problems come from the dataset's held-out split (``source="val"``) when the robot is one
of its robots, else they are drawn fresh: configurations uniform inside the limits the
dataset drew from (:meth:`~robossl_ggik.dataset.IKProblems.sampling_robot`), their FK as
goals. Fresh draws use the evaluator's own generator (``robossl.evaluation.generator``), so
they never replay the training problems, which the dataset draws from the run seed itself.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from robossl.errors import ConfigError
from robossl_ggik.dataset import IKProblems
from robossl_robots import robots as robots_mod
from robossl_robots.robots import Robot


def dataset_of(ctx) -> IKProblems | None:
    """The run's ``ggik.ik_problems`` dataset, None without one; another dataset is an error."""
    dm = ctx.datamodule
    if dm is None or isinstance(dm, IKProblems):
        return dm
    raise ConfigError(
        f"Evaluator `evaluators.{ctx.key}` reads its test problems from the ggik.ik_problems "
        f"dataset; the run's dataset is a {type(dm).__name__}. Use `dataset=ggik_ik_problems`."
    )


def dataset_robots(ctx) -> list[Robot]:
    """The named robots of the run's dataset ([] for a random-robot dataset or none)."""
    dm = dataset_of(ctx)
    return [] if dm is None else dm.robots


def named_robots(names: Sequence[str] | str | None) -> list[Robot]:
    """The robots of a config value: one name, a list of names, or None (none given)."""
    if isinstance(names, str):
        names = [names]
    return [robots_mod.get(n) for n in names or []]  # ConfigError on unknown names


def resolve_robots(ctx, robots: list[Robot]) -> list[Robot]:
    """Robots to evaluate: those given, else the dataset's robots, else all five."""
    return robots or dataset_robots(ctx) or named_robots(robots_mod.names())


def test_goals(
    ctx, robot: Robot, num: int, source: str, gen: torch.Generator
) -> tuple[torch.Tensor, str]:
    """Goals ``(P, 4, 4)`` of one robot and where they came from (``"val"`` or ``"fresh"``).

    ``source="val"`` takes up to ``num`` held-out problems of that robot from the dataset and
    falls back to fresh draws for a robot the dataset does not have (or an empty split).
    """
    dm = dataset_of(ctx)
    if source == "val" and dm is not None:
        goals = dm.held_out_goals(robot.name, num)
        if goals is not None:
            return goals, "val"
    sampler = robot if dm is None else dm.sampling_robot(robot)
    return robot.fk(sampler.sample(num, gen)), "fresh"
