"""Test robots and problems of the evaluators, and Algorithm 1 run in memory-sized chunks.

Test problems come from the datamodule's held-out split (``source="val"``) when the robot is
one of its robots, else they are drawn fresh: configurations uniform inside the limits, their
FK as goals. Fresh draws use a generator offset from the run seed, so they never replay the
training problems (which the datamodule draws from the run seed itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields

import torch

from robossl.errors import ConfigError
from robossl_ggik import robots as robots_mod
from robossl_ggik.robots import Robot
from robossl_ggik.sampling import Solutions, check_counts, sample_solutions

SOURCES = ("val", "fresh")


def generator(seed: int, offset: int) -> torch.Generator:
    """A torch generator for one evaluator: run seed plus a per-evaluator offset."""
    return torch.Generator().manual_seed(int(seed) * 1_000_003 + int(offset))


def require(ctx, what: str, datamodule: bool = False) -> None:
    """Fail clearly when the run has no model (or no datamodule where one is needed)."""
    if ctx.model is None:
        raise ConfigError(f"evaluator {ctx.key or what} needs a trained GGIK model (fit or ckpt)")
    if datamodule and ctx.datamodule is None:
        raise ConfigError(f"evaluator {ctx.key or what} needs the ggik.ik_problems dataset")


def check_positive(**values: int) -> None:
    """ConfigError naming the first argument that is not a positive integer."""
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(f"{name} must be a positive integer, got {value!r}")


def check_source(source: str) -> None:
    if source not in SOURCES:
        raise ConfigError(f"problems={source!r} must be one of {SOURCES}")


def _setup(dm) -> None:
    if dm is not None and getattr(dm, "data", None) is None:
        dm.setup("test")


def dataset_robots(ctx) -> list[Robot]:
    """The named robots of the run's dataset ([] for a random-robot dataset or none)."""
    dm = ctx.datamodule
    if dm is None or getattr(dm, "random", False):
        return []
    return list(dm.robot_list)


def resolve_robots(ctx, names: Sequence[str] | str | None) -> list[Robot]:
    """Robots to evaluate: the given names, else the dataset's robots, else all five."""
    if isinstance(names, str):
        names = [names]
    if names:
        return [robots_mod.get(n) for n in names]
    return dataset_robots(ctx) or [robots_mod.get(n) for n in robots_mod.names()]


def _limits(ctx, robot: Robot) -> tuple[torch.Tensor, torch.Tensor]:
    """The limits test configurations are drawn in: the robot's, unless the data ignore them."""
    dm = ctx.datamodule
    if dm is not None and not getattr(dm, "joint_limits", True):
        full = torch.full((robot.dof,), math.pi, dtype=torch.float64)
        return -full, full
    return robot.lower, robot.upper


def fresh_goals(ctx, robot: Robot, num: int, gen: torch.Generator) -> torch.Tensor:
    """``num`` goals ``(num, 4, 4)``: FK of configurations uniform inside the limits."""
    lo, hi = _limits(ctx, robot)
    q = lo + torch.rand(num, robot.dof, generator=gen, dtype=torch.float64) * (hi - lo)
    return robot.fk(q)


def _val_goals(ctx, robot: Robot, num: int) -> torch.Tensor | None:
    dm = ctx.datamodule
    index = next((i for i, r in enumerate(dataset_robots(ctx)) if r.name == robot.name), None)
    if index is None or not getattr(dm, "num_val", 0):
        return None
    _setup(dm)
    idx, goals = dm.problems("val")
    mine = (dm.data["robot"][idx] == index).nonzero().flatten()[:num]
    return goals[mine] if mine.numel() else None


def test_goals(
    ctx, robot: Robot, num: int, source: str, gen: torch.Generator
) -> tuple[torch.Tensor, str]:
    """Goals of one robot and where they came from (``"val"`` or ``"fresh"``).

    ``source="val"`` takes up to ``num`` held-out problems of that robot from the dataset and
    falls back to fresh draws for a robot the dataset does not have (or an empty split).
    """
    check_source(source)
    if source == "val":
        goals = _val_goals(ctx, robot, num)
        if goals is not None:
            return goals, "val"
    return fresh_goals(ctx, robot, num, gen), "fresh"


def solve(
    model,
    robot: Robot,
    goals: torch.Tensor,
    num_samples: int,
    keep: int,
    gen: torch.Generator | None,
    max_graphs: int = 2048,
) -> Solutions:
    """Algorithm 1 for all goals, ``max(1, max_graphs // num_samples)`` goals per pass.

    One pass decodes (goals x samples) graphs at once; the chunk bounds its memory (the dense
    EGNN holds N^2 messages of width ``hidden`` per graph).
    """
    check_counts(num_samples, keep)
    check_positive(max_graphs=max_graphs)
    step = max(1, max_graphs // num_samples)
    parts = [
        sample_solutions(model, robot, goals[i : i + step], num_samples, keep, gen)
        for i in range(0, goals.shape[0], step)
    ]
    names = [f.name for f in fields(Solutions)]
    return Solutions(*(torch.cat([getattr(p, n) for p in parts]) for n in names))
