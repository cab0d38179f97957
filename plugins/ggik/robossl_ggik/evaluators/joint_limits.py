"""Do GGIK's samples respect the joint limits it was trained inside? Fig 4.8 (section 4.8.7).

The model never enforces limits; it can only have learned them from the training data. We
report the share of samples with every joint inside its limits, the share per joint, and for
reference the share that configurations uniform on the circle would reach (the product over
joints of ``min(1, range / 2 pi)``). Angles are compared on the circle: each is shifted by a
multiple of 2 pi to its representative nearest the limits before counting and plotting.
"""

from __future__ import annotations

import math

import torch
from matplotlib.figure import Figure

from robossl import figures
from robossl.errors import ConfigError
from robossl.evaluation import Needs, generator, save_figure, write_table
from robossl.validation import NonNegativeFloat, PositiveInt
from robossl_ggik.arguments import Source
from robossl_ggik.evaluators.problems import dataset_robots, named_robots, test_goals
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import check_keep
from robossl_ggik.solver import solve
from robossl_robots.robots import Robot

__all__ = ["JointLimits", "nearest_in_limits", "uniform_within_rate"]


def uniform_within_rate(robot: Robot) -> float:
    """Share of configurations uniform on the torus that land inside the limits (mod 2 pi)."""
    width = (robot.upper - robot.lower).clamp(0, 2 * math.pi) / (2 * math.pi)
    return float(width.prod())


def nearest_in_limits(q: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """The representative ``q + 2 pi k`` of each angle closest to its limit interval.

    Angles are points on the circle: a sample recovered as -6.2 rad for a joint limited to
    [-3.07, -0.07] is 0.08 rad, 0.15 rad past the upper limit, not 3.1 rad below the lower one.
    """
    k = torch.arange(-2, 3, dtype=q.dtype)
    cand = q[..., None] + 2 * math.pi * k  # (..., dof, 5)
    lo, hi = lower.to(q)[..., None], upper.to(q)[..., None]
    dist = torch.relu(lo - cand) + torch.relu(cand - hi)
    return torch.gather(cand, -1, dist.argmin(-1, keepdim=True)).squeeze(-1)


def _choose(ctx, robot: Robot | None) -> Robot:
    if robot is not None:
        return robot
    robots = dataset_robots(ctx)
    panda = next((r for r in robots if r.name == "panda"), None)
    if panda is None and not robots:
        raise ConfigError("joint_limits: give robot=<name>; the dataset has no named robot")
    return panda or robots[0]


class JointLimits:
    """Share of sampled configurations inside the joint limits, per joint (Fig 4.8).

    Args:
        robot: robot name; None: the dataset's Panda, else its first robot.
        num_problems: goals (1,000 in the dissertation).
        num_samples: samples per goal.
        keep: best samples kept and checked per goal (``keep == num_samples``: all samples).
        problems: ``"val"`` or ``"fresh"`` (see :mod:`.problems`).
        tol: radians a joint may exceed its limit and still count as inside.
        max_points: configurations drawn in the figure (a random subset).
        max_graphs: graphs per decoder pass.
        chunk_edges: node pairs per decoder pass (speed only); None: the calibrated chunk.
    """

    caption = (
        "Share of GGIK's samples inside the joint limits the model never sees, beside uniform "
        "random angles (Fig. 4.8)."
    )
    headline = {
        "within_limits_rate": "samples with every joint inside its limits, fraction",
        "uniform_within_rate": "baseline: uniform random angles in [-pi, pi), fraction",
        "max_violation_rad": "largest excursion past a limit [rad]",
    }
    needs = Needs(model=GGIK)

    def __init__(
        self,
        robot: str | None = None,
        num_problems: PositiveInt = 1000,
        num_samples: PositiveInt = 32,
        keep: PositiveInt = 32,
        problems: Source = "val",
        tol: NonNegativeFloat = 1e-6,
        max_points: PositiveInt = 4000,
        max_graphs: PositiveInt = 2048,
        chunk_edges: PositiveInt | None = None,
    ):
        check_keep(num_samples, keep)
        self.robot = next(iter(named_robots(robot)), None)
        self.num_problems, self.problems = num_problems, problems
        self.num_samples, self.keep, self.tol = num_samples, keep, float(tol)
        self.max_points, self.max_graphs = max_points, max_graphs
        self.chunk_edges = chunk_edges

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``joint_limits.csv/.md`` and ``joint_limits.png``; return the shares."""
        robot = _choose(ctx, self.robot)
        gen = generator(ctx)
        goals, _ = test_goals(ctx, robot, self.num_problems, self.problems, gen)
        sol = solve(
            robot,
            goals,
            self.num_samples,
            self.keep,
            model=ctx.model,
            generator=gen,
            max_graphs=self.max_graphs,
            chunk_edges=self.chunk_edges,
        )
        lo, hi = robot.lower.to(sol.q), robot.upper.to(sol.q)
        q = nearest_in_limits(sol.q.reshape(-1, robot.dof), lo, hi)
        inside = (q >= lo - self.tol) & (q <= hi + self.tol)  # (S, dof)
        violation = torch.relu(torch.maximum(lo - q, q - hi))
        rows = [
            {
                "joint": j + 1,
                "lower": float(lo[j]),
                "upper": float(hi[j]),
                "within_rate": float(inside[:, j].double().mean()),
                "max_violation_rad": float(violation[:, j].max()),
            }
            for j in range(robot.dof)
        ]
        all_in = inside.all(-1).double().mean()
        rows.append(
            {
                "joint": "all",
                "lower": float("nan"),
                "upper": float("nan"),
                "within_rate": float(all_in),
                "max_violation_rad": max(r["max_violation_rad"] for r in rows),
            }
        )
        title = (
            f"{robot.name}: share of {q.shape[0]} GGIK samples ({goals.shape[0]} goals, "
            f"{self.keep} of {self.num_samples} kept) inside the joint limits (Fig 4.8). "
            f"Uniform random configurations: {uniform_within_rate(robot):.4f}."
        )
        write_table(rows, ctx.output_dir, "joint_limits", title=title, float_format=".4f")
        self._plot(ctx, robot, q, gen)
        metrics = {"within_limits_rate": float(all_in)}
        metrics["uniform_within_rate"] = uniform_within_rate(robot)
        metrics.update({f"joint{r['joint']}/within_rate": r["within_rate"] for r in rows[:-1]})
        metrics["max_violation_rad"] = rows[-1]["max_violation_rad"]
        return metrics

    def _plot(self, ctx, robot: Robot, q: torch.Tensor, gen: torch.Generator) -> None:
        """Fig 4.8: per joint, the sampled angles (blue) over the limits (green bars)."""
        pick = torch.randperm(q.shape[0], generator=gen)[: self.max_points]
        q = q[pick].numpy()
        fig = Figure(figsize=(1.6 + 0.9 * robot.dof, 3.4), layout="constrained")
        ax = fig.subplots()
        for j in range(robot.dof):
            lo, hi = float(robot.lower[j]), float(robot.upper[j])
            ax.bar(j + 1, hi - lo, bottom=lo, width=0.7, color="tab:green", alpha=0.3)
            jitter = (torch.rand(q.shape[0], generator=gen).numpy() - 0.5) * 0.5
            ax.scatter(j + 1 + jitter, q[:, j], s=1.5, color="tab:blue", alpha=0.4)
        ax.set_xticks(range(1, robot.dof + 1))
        ax.set_xlabel("joint")
        ax.set_ylabel("angle [rad]")
        low = min(float(robot.lower.min()), float(q.min()), -math.pi)
        high = max(float(robot.upper.max()), float(q.max()), math.pi)
        ax.set_ylim(low - 0.2, high + 0.2)
        figures.fit_title(ax, f"{robot.name}: GGIK samples (blue) and joint limits (green)")
        save_figure(ctx, fig, "joint_limits")
