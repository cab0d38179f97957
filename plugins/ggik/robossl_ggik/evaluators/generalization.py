"""Generalisation to robots not seen in training, Table 4.3 (dissertation section 4.8.2).

The test robots are named robots (the dissertation: KUKA, LWA4D, LWA4P, UR10 for a model
trained on random robots) and, optionally, robots drawn by Algorithm 2 with a generator offset
from the run seed, so they are not the training robots (which the dataset draws from the seed
itself). Each is scored as in :mod:`~robossl_ggik.evaluators.accuracy`, on fresh problems.
A test robot that the dataset trains on is flagged ``seen: yes`` in the table.
"""

from __future__ import annotations

from collections.abc import Sequence

from robossl.errors import ConfigError
from robossl_ggik import robots as robots_mod
from robossl_ggik.evaluators.accuracy import box_plot, evaluate_robots
from robossl_ggik.evaluators.problems import (
    check_positive,
    dataset_robots,
    generator,
    require,
)
from robossl_ggik.evaluators.tables import write_table
from robossl_ggik.robots import Robot
from robossl_ggik.sampling import check_counts

__all__ = ["Generalization"]

_OFFSET = 43


class Generalization:
    """Evaluator ``ggik.generalization``: Table 4.3.

    Args:
        robots: named test robots (``[kuka, lwa4d, lwa4p, ur10]`` as in the dissertation).
        random_robots: how many Algorithm-2 robots to add (0: none).
        random_dof: DOFs of those robots, used in turn.
        num_problems: goals per robot (2,000).
        num_samples: samples per goal (50 in Table 4.3).
        keep: best samples kept per goal (50).
        pos_tol_mm, rot_tol_deg: success thresholds.
        baseline_random: also score uniformly random configurations.
        max_graphs: graphs per decoder pass.
        seed: the run seed (injected).
    """

    def __init__(
        self,
        robots: Sequence[str] = ("kuka", "lwa4d", "lwa4p", "ur10"),
        random_robots: int = 0,
        random_dof: Sequence[int] = (6, 7),
        num_problems: int = 2000,
        num_samples: int = 50,
        keep: int = 50,
        pos_tol_mm: float = 1.0,
        rot_tol_deg: float = 1.0,
        baseline_random: bool = True,
        max_graphs: int = 2048,
        seed: int = 0,
    ):
        check_positive(num_problems=num_problems, max_graphs=max_graphs)
        check_counts(num_samples, keep)
        if isinstance(robots, str):
            robots = [robots]
        self.robots = [robots_mod.get(n) for n in robots or []]  # ConfigError on unknown names
        if int(random_robots) < 0:
            raise ConfigError(f"random_robots must be >= 0, got {random_robots}")
        self.random_robots, self.random_dof = int(random_robots), [int(d) for d in random_dof]
        if self.random_robots and (not self.random_dof or min(self.random_dof) < 2):
            raise ConfigError(f"random_dof must list DOFs >= 2, got {list(random_dof)}")
        if not self.robots and not self.random_robots:
            raise ConfigError("no test robots: give robots=[...] or random_robots > 0")
        self.num_problems, self.num_samples, self.keep = num_problems, num_samples, keep
        self.tol = (float(pos_tol_mm), float(rot_tol_deg))
        self.baseline_random, self.max_graphs, self.seed = baseline_random, max_graphs, seed

    def _random_robots(self) -> list[Robot]:
        gen = generator(self.seed, _OFFSET + 1)
        out = []
        for i in range(self.random_robots):
            dof = self.random_dof[i % len(self.random_dof)]
            r = robots_mod.random(dof, gen)
            out.append(Robot(f"random{i}-{dof}dof", r.chain, r.lower, r.upper))
        return out

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``generalization.csv/.md`` and a box plot; return pooled and per-robot stats."""
        require(ctx, "generalization")
        robots = self.robots + self._random_robots()
        trained = {r.name for r in dataset_robots(ctx)}
        seen = {r.name: {"seen": "yes" if r.name in trained else "no"} for r in robots}
        rows, metrics, boxes = evaluate_robots(
            ctx,
            robots,
            num_problems=self.num_problems,
            num_samples=self.num_samples,
            keep=self.keep,
            source="fresh",
            pos_tol_mm=self.tol[0],
            rot_tol_deg=self.tol[1],
            baseline_random=self.baseline_random,
            max_graphs=self.max_graphs,
            gen=generator(self.seed, _OFFSET),
            extra=seen,
        )
        if len(robots) == 1:  # evaluate_robots prefixes per robot only when there are several
            metrics.update({f"{robots[0].name}/{k}": v for k, v in metrics.items() if "/" not in k})
        metrics["seen_robots"] = float(sum(v["seen"] == "yes" for v in seen.values()))
        title = (
            "GGIK on robots not seen in training (Table 4.3 layout); `seen: yes` marks a robot "
            "that is in the training data after all."
        )
        write_table(rows, ctx.output_dir, "generalization", title)
        box_plot(ctx, boxes, "generalization_box", "GGIK on unseen robots")
        return metrics
