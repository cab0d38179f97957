"""Generalisation to robots not seen in training, Table 4.3 (dissertation section 4.8.2).

The test robots are named robots (the dissertation: KUKA, LWA4D, LWA4P, UR10 for a model
trained on random robots) and, optionally, robots drawn by Algorithm 2 with the evaluator's own
generator (stream ``robots``), so they are not the training robots (which the dataset draws
from the run seed itself). Each is scored as in :mod:`~robossl_ggik.evaluators.accuracy`, on
fresh problems. A test robot that the dataset trains on is flagged ``seen: yes`` in the table.
"""

from __future__ import annotations

from collections.abc import Sequence

from robossl.errors import ConfigError
from robossl.evaluation import Needs, generator, write_table
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveInt
from robossl_ggik.arguments import DOFs
from robossl_ggik.evaluators.accuracy import box_plot, evaluate_robots
from robossl_ggik.evaluators.problems import dataset_robots, named_robots
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import check_keep
from robossl_robots import robots as robots_mod
from robossl_robots.robots import Robot

__all__ = ["Generalization"]


class Generalization:
    """IK errors on robots never seen in training (Table 4.3).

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
        chunk_edges: node pairs per decoder pass (speed only); None: the calibrated chunk.
    """

    caption = (
        "GGIK on robots it was or was not trained on, beside random configurations "
        "(Table 4.3): whether the model generalises across kinematic structures."
    )
    headline = {
        "success_rate": "goals solved to 1 mm and 1 deg by the best sample, fraction",
        "pos_err_mm_mean": "mean position error of the kept samples [mm]",
        "random/pos_err_mm_mean": "baseline: random configurations [mm]",
    }
    needs = Needs(model=GGIK)

    def __init__(
        self,
        robots: Sequence[str] | str = ("kuka", "lwa4d", "lwa4p", "ur10"),
        random_robots: NonNegativeInt = 0,
        random_dof: DOFs = (6, 7),
        num_problems: PositiveInt = 2000,
        num_samples: PositiveInt = 50,
        keep: PositiveInt = 50,
        pos_tol_mm: NonNegativeFloat = 1.0,
        rot_tol_deg: NonNegativeFloat = 1.0,
        baseline_random: bool = True,
        max_graphs: PositiveInt = 2048,
        chunk_edges: PositiveInt | None = None,
    ):
        check_keep(num_samples, keep)
        self.robots = named_robots(robots)
        if not self.robots and not random_robots:
            raise ConfigError("no test robots: give robots=[...] or random_robots > 0")
        self.random_robots, self.random_dof = random_robots, [int(d) for d in random_dof]
        self.num_problems, self.num_samples, self.keep = num_problems, num_samples, keep
        self.tol = (float(pos_tol_mm), float(rot_tol_deg))
        self.baseline_random, self.max_graphs = baseline_random, max_graphs
        self.chunk_edges = chunk_edges

    def _random_robots(self, ctx) -> list[Robot]:
        gen = generator(ctx, "robots")
        out = []
        for i in range(self.random_robots):
            dof = self.random_dof[i % len(self.random_dof)]
            r = robots_mod.random(dof, gen)
            out.append(Robot(f"random{i}-{dof}dof", r.chain, r.lower, r.upper))
        return out

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``generalization.csv/.md`` and a box plot; return pooled and per-robot stats."""
        robots = self.robots + self._random_robots(ctx)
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
            chunk_edges=self.chunk_edges,
            gen=generator(ctx),
            extra=seen,
        )
        if len(robots) == 1:  # evaluate_robots prefixes per robot only when there are several
            metrics.update({f"{robots[0].name}/{k}": v for k, v in metrics.items() if "/" not in k})
        metrics["seen_robots"] = float(sum(v["seen"] == "yes" for v in seen.values()))
        title = (
            "GGIK on robots not seen in training (Table 4.3 layout); `seen: yes` marks a robot "
            "that is in the training data after all."
        )
        write_table(rows, ctx.output_dir, "generalization", title=title, float_format=".2f")
        box_plot(ctx, boxes, "generalization_box", "GGIK on unseen robots")
        return metrics
