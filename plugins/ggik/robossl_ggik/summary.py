"""Table 4.1's statistics of one GGIK model on random reachable goals, beside a baseline.

What ``robossl ggik evaluate`` prints: a quick check of a checkpoint on any robot, without a
dataset or a run. Goals are the FK of configurations uniform inside the limits; the baseline
is uniformly random configurations scored against the same goals.
"""

from __future__ import annotations

import os

import torch

from robossl_ggik.evaluators.table_statistics import error_stats
from robossl_ggik.solver import solve
from robossl_robots import kinematics as kin
from robossl_robots import robots as robots_mod


def summarize(
    robot: robots_mod.Robot | str,
    checkpoint: str | os.PathLike[str] | None,
    num_goals: int = 200,
    num_samples: int = 32,
    keep: int = 32,
    refine: bool = False,
    seed: int = 0,
    refine_iters: int = 100,
) -> dict[str, float]:
    """Per goal mean/min/max over the ``keep`` samples; then mean, Q1, Q3 over goals (mm, deg).

    Returns:
        ``pos_mm_<stat>``, ``rot_deg_<stat>``, the same under ``random_`` for uniformly random
        configurations, and ``best_within_1mm_1deg`` (share of goals whose best sample is).
    """
    robot = robots_mod.get(robot) if isinstance(robot, str) else robot
    gen = torch.Generator().manual_seed(seed)
    goals = robot.fk(robot.sample(num_goals, gen))
    res = solve(
        robot,
        goals,
        num_samples,
        keep,
        refine,
        checkpoint,
        refine_iters=refine_iters,
        generator=gen,
        seeds="ggik",  # the checkpoint's samples refined, not random seeds
    )
    rand_q = robot.sample(num_goals * keep, gen).reshape(num_goals, keep, -1)
    rand_pos, rand_rot = kin.pose_error(robot.fk(rand_q), goals[:, None])
    out: dict[str, float] = {}
    for name, pos, rot in (("", res.pos_err, res.rot_err), ("random_", rand_pos, rand_rot)):
        for unit, err in (("pos_mm", 1e3 * pos), ("rot_deg", torch.rad2deg(rot))):
            out.update({f"{name}{unit}_{k}": v for k, v in error_stats(err).items()})
    best_ok = (res.pos_err[:, 0] < 1e-3) & (torch.rad2deg(res.rot_err[:, 0]) < 1.0)
    out["best_within_1mm_1deg"] = float(best_ok.double().mean())
    return out
