"""How many distinct solutions does GGIK sample per goal? Figs 4.4-4.6 (section 4.8.3).

Joint configurations live on the torus (S^1)^n. Each angle is embedded as (cos, sin), so the
euclidean distance of the embeddings is the product metric of the chordal distance on S^1
(angles pi and -pi coincide). DBSCAN (scikit-learn) with ``min_samples=1`` (as the
dissertation: a single sample may form a cluster) counts the clusters of the ``num_samples``
samples of each goal, for each radius ``eps``; histograms of those counts are Fig 4.6. For one
goal, ``scatter_samples`` samples are drawn pairwise per joint (Figs 4.4 and 4.5), coloured by
pose error (metres + radians, lighter = more accurate).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from matplotlib.figure import Figure

from robossl import figures
from robossl.errors import ConfigError
from robossl.evaluation import Needs, generator, save_figure, write_table
from robossl.validation import NonNegativeInt, PositiveInt
from robossl_ggik.arguments import PositiveFloats, Source
from robossl_ggik.evaluators.problems import dataset_robots, named_robots, test_goals
from robossl_ggik.model import GGIK
from robossl_ggik.solver import solve
from robossl_robots.robots import Robot

__all__ = ["Multimodality", "count_clusters", "torus_embedding"]


def torus_embedding(q: np.ndarray | torch.Tensor) -> np.ndarray:
    """``(S, dof)`` angles -> ``(S, 2 dof)`` points (cos, sin per joint) in R^(2 dof)."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([np.cos(q), np.sin(q)], axis=-1)


def count_clusters(q: np.ndarray | torch.Tensor, eps: float) -> int:
    """DBSCAN clusters of configurations ``(S, dof)`` under the chordal torus metric.

    ``min_samples=1`` makes every sample a core point, so there is no noise label and the
    count equals the connected components of the ``eps``-neighbourhood graph.
    """
    from sklearn.cluster import DBSCAN

    if not eps > 0:
        raise ConfigError(f"eps must be > 0, got {eps}")
    labels = DBSCAN(eps=float(eps), min_samples=1).fit(torus_embedding(q)).labels_
    return int(len(set(labels.tolist())))


def _choose(ctx, robot: Robot | None) -> Robot:
    if robot is not None:
        return robot
    robots = dataset_robots(ctx)
    if not robots:
        raise ConfigError("multimodality: give robot=<name>; the dataset has no named robot")
    return robots[0]


class Multimodality:
    """Distinct IK solutions per goal by DBSCAN on the joint torus (Figs 4.4-4.6).

    Args:
        robot: robot name; None: the dataset's first robot (the dissertation clusters the
            UR10, whose goals have at most 8 solutions, and scatters the KUKA and UR10).
        num_problems: goals clustered (2,000).
        num_samples: samples per goal (32), all kept.
        eps: DBSCAN radii (0.01, 0.1, 1).
        scatter_samples: samples drawn for the pairwise scatter of one goal (1,000; 0: none).
        problems: ``"val"`` or ``"fresh"`` (see :mod:`.problems`).
        max_graphs: graphs per decoder pass.
        chunk_edges: node pairs per decoder pass (speed only); None: the calibrated chunk.
    """

    caption = (
        "How many distinct IK solutions GGIK's samples for one goal form (DBSCAN clusters "
        "on the joint torus, Figs. 4.4-4.6)."
    )
    headline = {"eps_*/clusters_mean": "mean clusters per goal at that DBSCAN radius"}
    needs = Needs(model=GGIK)

    def __init__(
        self,
        robot: str | None = None,
        num_problems: PositiveInt = 2000,
        num_samples: PositiveInt = 32,
        eps: PositiveFloats = (0.01, 0.1, 1.0),
        scatter_samples: NonNegativeInt = 1000,
        problems: Source = "val",
        max_graphs: PositiveInt = 2048,
        chunk_edges: PositiveInt | None = None,
    ):
        self.robot = next(iter(named_robots(robot)), None)
        self.num_problems, self.num_samples = num_problems, num_samples
        self.eps = [float(e) for e in eps]
        self.scatter_samples, self.problems, self.max_graphs = scatter_samples, problems, max_graphs
        self.chunk_edges = chunk_edges

    def _solve(self, ctx, robot: Robot, goals: torch.Tensor, n: int, gen: torch.Generator):
        """All ``n`` samples of each goal (none dropped: the clusters are of every sample)."""
        return solve(
            robot,
            goals,
            n,
            n,
            model=ctx.model,
            generator=gen,
            max_graphs=self.max_graphs,
            chunk_edges=self.chunk_edges,
        )

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``clusters.csv/.md``, ``cluster_counts.csv``, ``clusters.png``,
        ``pairwise.png``; return the mean and median cluster count per radius."""
        robot = _choose(ctx, self.robot)
        gen = generator(ctx)
        goals, _ = test_goals(ctx, robot, self.num_problems, self.problems, gen)
        n = self.num_samples
        sol = self._solve(ctx, robot, goals, n, gen)
        q = sol.q.numpy()
        counts = np.array([[count_clusters(qi, e) for e in self.eps] for qi in q])
        self._write_counts(ctx, counts)
        rows, metrics = [], {}
        for j, e in enumerate(self.eps):
            c = counts[:, j]
            row = {
                "eps": e,
                "clusters_mean": float(c.mean()),
                "clusters_median": float(np.median(c)),
                "clusters_q1": float(np.quantile(c, 0.25)),
                "clusters_q3": float(np.quantile(c, 0.75)),
                "clusters_max": float(c.max()),
                "share_single_cluster": float((c == 1).mean()),
            }
            rows.append(row)
            metrics[f"eps_{e:g}/clusters_mean"] = row["clusters_mean"]
            metrics[f"eps_{e:g}/clusters_median"] = row["clusters_median"]
            ctx.log.add_histogram(f"eval/{ctx.key}/eps_{e:g}/clusters", torch.as_tensor(c))
        title = (
            f"{robot.name}: DBSCAN clusters (min_samples=1, chordal torus metric) of {n} GGIK "
            f"samples for each of {goals.shape[0]} goals (Fig 4.6)."
        )
        write_table(rows, ctx.output_dir, "clusters", title=title, float_format=".2f")
        self._histograms(ctx, robot, counts)
        if self.scatter_samples:
            self._scatter(ctx, robot, goals[:1], gen)
        return metrics

    def _write_counts(self, ctx, counts: np.ndarray) -> None:
        header = ",".join(["problem"] + [f"eps_{e:g}" for e in self.eps])
        body = np.column_stack([np.arange(len(counts)), counts])
        np.savetxt(
            ctx.output_dir / "cluster_counts.csv", body, "%d", ",", header=header, comments=""
        )

    def _histograms(self, ctx, robot: Robot, counts: np.ndarray) -> None:
        fig = Figure(figsize=(3.2 * len(self.eps), 2.8), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(self.eps), sharey=True))
        top = int(counts.max())
        for j, (ax, e) in enumerate(zip(axes, self.eps, strict=True)):
            ax.hist(counts[:, j], bins=np.arange(0.5, top + 1.5), color="tab:blue", rwidth=0.85)
            ax.set_title(f"({chr(97 + j)}) eps = {e:g}", fontsize=9)
            ax.set_xlabel("clusters per goal")
            figures.integer_axis(ax, "both")
        axes[0].set_ylabel("goals")
        fig.suptitle(f"{robot.name}: DBSCAN clusters of GGIK samples", fontsize=9)
        save_figure(ctx, fig, "clusters")

    def _scatter(self, ctx, robot: Robot, goal: torch.Tensor, gen: torch.Generator) -> None:
        """Figs 4.4 / 4.5: all joint pairs of ``scatter_samples`` samples for one goal."""
        s = self.scatter_samples
        sol = self._solve(ctx, robot, goal, s, gen)
        q = sol.q[0].numpy()
        err = (sol.pos_err[0] + sol.rot_err[0]).numpy()
        np.savetxt(
            ctx.output_dir / "pairwise_samples.csv",
            np.column_stack([q, err]),
            delimiter=",",
            header=",".join([f"q{j + 1}" for j in range(robot.dof)] + ["pose_err"]),
            comments="",
        )
        d = robot.dof
        fig = Figure(figsize=(1.5 * d + 0.6, 1.5 * d + 0.6), layout="constrained")
        axes = fig.subplots(d, d, squeeze=False)
        order = np.argsort(-err)  # accurate (light) samples drawn last, on top
        for i in range(d):
            for j in range(d):
                ax = axes[i, j]
                ax.set_xlim(-math.pi, math.pi)
                ax.set_xticks([])
                ax.set_yticks([])
                if i == j:
                    ax.hist(q[:, i], bins=36, range=(-math.pi, math.pi), color="0.5")
                    ax.set_title(f"theta{i + 1}", fontsize=7, pad=2)
                    continue
                ax.set_ylim(-math.pi, math.pi)
                ax.scatter(q[order, j], q[order, i], c=-err[order], cmap="viridis", s=1.0)
        for k in range(d):  # the grid's outer labels name each column's and row's joint
            axes[-1, k].set_xlabel(f"theta{k + 1} [rad]", fontsize=7)
            axes[k, 0].set_ylabel(f"theta{k + 1} [rad]", fontsize=7)
        fig.suptitle(
            f"{robot.name}: {s} GGIK samples for one goal (lighter = lower pose error)", fontsize=9
        )
        save_figure(ctx, fig, "pairwise")
