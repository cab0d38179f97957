"""Accuracy of the kept GGIK samples, Tables 4.1 / 4.2 (dissertation section 4.8.1).

For each robot: ``num_problems`` goals, ``num_samples`` samples each (Algorithm 1), the best
``keep`` by pose error; the row gives, over problems, the mean of the per-problem mean / min /
max error and the quartiles of the per-problem mean, in mm and degrees. With several robots
(the multi-robot model of Table 4.2) each gets a row and the pooled problems a row ``all``.

A baseline measured in the same run: the same selection applied to ``num_samples`` uniformly
random configurations per goal, which is what an untrained sampler would score.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from robossl import figures
from robossl.evaluation import Needs, generator, save_figure, track, write_table
from robossl.validation import NonNegativeFloat, PositiveInt
from robossl_ggik.arguments import Source
from robossl_ggik.evaluators.problems import named_robots, resolve_robots, test_goals
from robossl_ggik.evaluators.table_statistics import accuracy_stats, paired_counts, table_row
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import check_keep
from robossl_ggik.solver import solve
from robossl_robots.ik import select_best
from robossl_robots.robots import Robot

__all__ = ["Accuracy", "evaluate_robots"]


def random_baseline(
    robot: Robot, goals: torch.Tensor, num_samples: int, keep: int, gen: torch.Generator
):
    """The best ``keep`` of ``num_samples`` uniform random configurations per goal."""
    q = robot.sample(goals.shape[0] * num_samples, gen).reshape(goals.shape[0], num_samples, -1)
    return select_best(robot, q, goals, keep)


def evaluate_robots(
    ctx,
    robots: Sequence[Robot],
    *,
    num_problems: int,
    num_samples: int,
    keep: int,
    source: str,
    pos_tol_mm: float,
    rot_tol_deg: float,
    baseline_random: bool,
    max_graphs: int,
    chunk_edges: int | None,
    gen: torch.Generator,
    extra: dict[str, dict] | None = None,
) -> tuple[list[dict], dict[str, float], dict[str, torch.Tensor]]:
    """Score GGIK on each robot; shared by the accuracy and generalisation evaluators.

    Returns:
        Table rows, flat metrics (pooled stats unprefixed, per robot ``<robot>/...`` when there
        are several, the random baseline under ``random/``, and under ``vs_random/`` how many
        problems GGIK's mean position error beats the baseline's on, loses or ties: the sign
        test over problems) and per-robot per-problem mean position errors in mm (box plots).
    """
    rows, metrics, boxes = [], {}, {}
    pooled: dict[str, list[list[torch.Tensor]]] = {"ggik": [[], []], "random": [[], []]}
    sample_label = f"{keep} of {num_samples}"
    for robot in track(ctx, robots, "robots"):
        goals, where = test_goals(ctx, robot, num_problems, source, gen)
        sol = solve(
            robot,
            goals,
            num_samples,
            keep,
            model=ctx.model,
            generator=gen,
            max_graphs=max_graphs,
            chunk_edges=chunk_edges,
        )
        stats = accuracy_stats(sol.pos_err, sol.rot_err, pos_tol_mm, rot_tol_deg)
        info = {"problems": goals.shape[0], "samples": sample_label, "source": where}
        info.update((extra or {}).get(robot.name, {}))
        rows.append(table_row(robot.name, stats, info))
        pooled["ggik"][0].append(sol.pos_err)
        pooled["ggik"][1].append(sol.rot_err)
        boxes[robot.name] = sol.pos_err.mean(1) * 1000
        ctx.log.add_histogram(f"eval/{ctx.key}/{robot.name}/pos_err_mm", sol.pos_err * 1000)
        ctx.log.add_histogram(f"eval/{ctx.key}/{robot.name}/rot_err_deg", sol.rot_err.rad2deg())
        if len(robots) > 1:
            metrics.update({f"{robot.name}/{k}": v for k, v in stats.items()})
        if baseline_random:
            base = random_baseline(robot, goals, num_samples, keep, gen)
            stats = accuracy_stats(base.pos_err, base.rot_err, pos_tol_mm, rot_tol_deg)
            closer = paired_counts(sol.pos_err.mean(1), base.pos_err.mean(1), "vs_random/")
            for key, count in closer.items():
                metrics[key] = metrics.get(key, 0.0) + count
                if len(robots) > 1:
                    metrics[f"{robot.name}/{key}"] = count
            rows.append(table_row(f"{robot.name} (random q)", stats, info))
            boxes[f"{robot.name}\n(random q)"] = base.pos_err.mean(1) * 1000
            pooled["random"][0].append(base.pos_err)
            pooled["random"][1].append(base.rot_err)
    for name, (pos, rot) in pooled.items():
        if not pos:
            continue
        stats = accuracy_stats(torch.cat(pos), torch.cat(rot), pos_tol_mm, rot_tol_deg)
        prefix = "" if name == "ggik" else "random/"
        metrics.update({f"{prefix}{k}": v for k, v in stats.items()})
        if len(robots) > 1:
            label = "all" if name == "ggik" else "all (random q)"
            info = {"problems": sum(p.shape[0] for p in pos), "samples": sample_label, "source": ""}
            rows.append(table_row(label, stats, {**info, **_blank(extra)}))
    return rows, metrics, boxes


def _blank(extra: dict[str, dict] | None) -> dict:
    """Empty cells for the extra columns of the pooled row."""
    first = next(iter((extra or {}).values()), {})
    return {k: "" for k in first}


def box_plot(ctx, boxes: dict[str, torch.Tensor], name: str, title: str) -> None:
    """Per-problem mean position errors per robot and its random baseline (Fig 4.3 layout)."""
    fig, axes = figures.new_figure(1, 1, panel=(1.6 + 1.1 * len(boxes), 3.2))
    ax = axes[0, 0]
    ax.boxplot([b.numpy() for b in boxes.values()], showfliers=False)
    ax.set_xticks(range(1, len(boxes) + 1), list(boxes), rotation=20)
    ax.set(xlabel="robot (sampler)", ylabel="per-problem mean position error [mm]")
    figures.fit_title(ax, f"{title} (boxes: quartiles, whiskers 1.5 IQR)")
    save_figure(ctx, fig, name)


class Accuracy:
    """Position and rotation errors of the kept IK samples per robot (Tables 4.1 / 4.2).

    Args:
        robots: robot names; None: the dataset's robots (all five for a random-robot dataset).
        num_problems: goals per robot (2,000 in the dissertation).
        num_samples: ``N`` samples drawn per goal (32).
        keep: ``M`` best samples kept and scored per goal (32).
        problems: ``"val"`` (the dataset's held-out problems of that robot, fresh draws for a
            robot it lacks) or ``"fresh"`` (new uniform configurations inside the limits).
        pos_tol_mm, rot_tol_deg: success thresholds of ``success_rate``.
        baseline_random: also score uniformly random configurations (same N and M).
        max_graphs: graphs per decoder pass (memory bound).
        chunk_edges: node pairs per decoder pass (speed only); None: the calibrated chunk.
    """

    needs = Needs(model=GGIK)
    caption = (
        "Position and rotation errors of GGIK's kept IK samples per goal, beside the same "
        "selection from uniformly random configurations (Tables 4.1, 4.2)."
    )
    headline = {
        "success_rate": "goals whose best sample is within 1 mm and 1 deg, fraction",
        "pos_err_mm_mean": "mean position error of the kept samples [mm]",
        "rot_err_deg_mean": "mean rotation error of the kept samples [deg]",
        "random/pos_err_mm_mean": "baseline: random configurations [mm]",
        "vs_random/problems_ahead": "goals where the samples are closer than random ones",
        "vs_random/problems_decided": "goals not tied (the sign test's n)",
    }

    def __init__(
        self,
        robots: Sequence[str] | str | None = None,
        num_problems: PositiveInt = 2000,
        num_samples: PositiveInt = 32,
        keep: PositiveInt = 32,
        problems: Source = "val",
        pos_tol_mm: NonNegativeFloat = 1.0,
        rot_tol_deg: NonNegativeFloat = 1.0,
        baseline_random: bool = True,
        max_graphs: PositiveInt = 2048,
        chunk_edges: PositiveInt | None = None,
    ):
        check_keep(num_samples, keep)
        self.robots, self.num_problems = named_robots(robots), num_problems
        self.chunk_edges = chunk_edges
        self.num_samples, self.keep, self.problems = num_samples, keep, problems
        self.tol = (float(pos_tol_mm), float(rot_tol_deg))
        self.baseline_random, self.max_graphs = baseline_random, max_graphs

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``accuracy.csv/.md``, ``accuracy_box.png``; return the pooled statistics."""
        robots = resolve_robots(ctx, self.robots)
        rows, metrics, boxes = evaluate_robots(
            ctx,
            robots,
            num_problems=self.num_problems,
            num_samples=self.num_samples,
            keep=self.keep,
            source=self.problems,
            pos_tol_mm=self.tol[0],
            rot_tol_deg=self.tol[1],
            baseline_random=self.baseline_random,
            max_graphs=self.max_graphs,
            chunk_edges=self.chunk_edges,
            gen=generator(ctx),
        )
        title = (
            f"GGIK accuracy (Table 4.{'2' if len(robots) > 1 else '1'} layout): per problem the "
            f"mean/min/max over the kept samples, then mean, Q1, Q3 over problems. Success: best "
            f"sample within {self.tol[0]:g} mm and {self.tol[1]:g} deg."
        )
        write_table(rows, ctx.output_dir, "accuracy", title=title, float_format=".2f")
        box_plot(ctx, boxes, "accuracy_box", "GGIK per-problem mean position error")
        return metrics
