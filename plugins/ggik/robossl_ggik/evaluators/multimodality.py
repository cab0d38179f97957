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
from collections.abc import Sequence

import numpy as np
import torch
from matplotlib.figure import Figure

from robossl.errors import ConfigError
from robossl_ggik import robots as robots_mod
from robossl_ggik.evaluators.problems import (
    check_positive,
    check_source,
    dataset_robots,
    generator,
    require,
    solve,
    test_goals,
)
from robossl_ggik.evaluators.tables import save_figure, write_table
from robossl_ggik.robots import Robot
from robossl_ggik.sampling import check_counts

__all__ = ["Multimodality", "count_clusters", "torus_embedding"]

_OFFSET = 53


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


def _choose(ctx, name: str | None) -> Robot:
    if name is not None:
        return robots_mod.get(name)
    robots = dataset_robots(ctx)
    if not robots:
        raise ConfigError("multimodality: give robot=<name>; the dataset has no named robot")
    return robots[0]


class Multimodality:
    """Evaluator ``ggik.multimodality``: Fig 4.6 histograms and Figs 4.4 / 4.5 scatter.

    Args:
        robot: robot name; None: the dataset's first robot (the dissertation clusters the
            UR10, whose goals have at most 8 solutions, and scatters the KUKA and UR10).
        num_problems: goals clustered (2,000).
        num_samples: samples per goal (32), all kept.
        eps: DBSCAN radii (0.01, 0.1, 1).
        scatter_samples: samples drawn for the pairwise scatter of one goal (1,000; 0: none).
        problems: ``"val"`` or ``"fresh"`` (see :mod:`.problems`).
        max_graphs: graphs per decoder pass.
        seed: the run seed (injected).
    """

    def __init__(
        self,
        robot: str | None = None,
        num_problems: int = 2000,
        num_samples: int = 32,
        eps: Sequence[float] = (0.01, 0.1, 1.0),
        scatter_samples: int = 1000,
        problems: str = "val",
        max_graphs: int = 2048,
        seed: int = 0,
    ):
        check_positive(num_problems=num_problems, max_graphs=max_graphs)
        check_counts(num_samples, num_samples)
        check_source(problems)
        self.eps = [float(e) for e in eps]
        if not self.eps or min(self.eps) <= 0:
            raise ConfigError(f"eps must list positive radii, got {list(eps)}")
        if int(scatter_samples) < 0:
            raise ConfigError(f"scatter_samples must be >= 0, got {scatter_samples}")
        self.robot, self.num_problems, self.num_samples = robot, num_problems, num_samples
        self.scatter_samples, self.problems = int(scatter_samples), problems
        self.max_graphs, self.seed = max_graphs, seed

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``clusters.csv/.md``, ``cluster_counts.csv``, ``clusters.png``,
        ``pairwise.png``; return the mean and median cluster count per radius."""
        require(ctx, "multimodality")
        robot = _choose(ctx, self.robot)
        gen = generator(self.seed, _OFFSET)
        goals, _ = test_goals(ctx, robot, self.num_problems, self.problems, gen)
        n = self.num_samples
        sol = solve(ctx.model, robot, goals, n, n, gen, self.max_graphs)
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
        write_table(rows, ctx.output_dir, "clusters", title)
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
        fig = Figure(figsize=(3.2 * len(self.eps), 2.8))
        axes = np.atleast_1d(fig.subplots(1, len(self.eps), sharey=True))
        top = int(counts.max())
        for j, (ax, e) in enumerate(zip(axes, self.eps, strict=True)):
            ax.hist(counts[:, j], bins=np.arange(0.5, top + 1.5), color="tab:blue", rwidth=0.85)
            ax.set_title(f"({chr(97 + j)}) eps = {e:g}", fontsize=9)
            ax.set_xlabel("clusters per goal")
        axes[0].set_ylabel("goals")
        fig.suptitle(f"{robot.name}: DBSCAN clusters of GGIK samples", fontsize=9, y=1.03)
        save_figure(ctx, fig, "clusters")

    def _scatter(self, ctx, robot: Robot, goal: torch.Tensor, gen: torch.Generator) -> None:
        """Figs 4.4 / 4.5: all joint pairs of ``scatter_samples`` samples for one goal."""
        s = self.scatter_samples
        sol = solve(ctx.model, robot, goal, s, s, gen, self.max_graphs)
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
        fig = Figure(figsize=(1.5 * d, 1.5 * d))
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
        fig.suptitle(
            f"{robot.name}: {s} GGIK samples for one goal (lighter = lower pose error)", fontsize=9
        )
        save_figure(ctx, fig, "pairwise")
