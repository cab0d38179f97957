"""GGIK as the initialiser of a local solver, Table 4.4 (dissertation section 4.8.5).

Three ways to produce ``keep`` solutions per goal, on the same goals:

- ``ggik``: Algorithm 1 (``num_samples`` samples, the best ``keep``);
- ``local+ggik``: those ``keep`` samples refined by the batched Levenberg-Marquardt solver of
  :mod:`robossl_robots.local_solver` (our counterpart of TRAC-IK), time of both included;
- ``local+random``: the same solver from ``keep`` uniform random configurations.

Errors use the table layout of :mod:`.table_statistics`; the time per solution is the wall time of a
chunk of goals divided by its number of solutions, with mean and std over chunks.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import torch

from robossl import figures
from robossl.evaluation import Needs, generator, progress, save_figure, write_table
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveInt
from robossl_ggik.arguments import Source
from robossl_ggik.evaluators.problems import named_robots, resolve_robots, test_goals
from robossl_ggik.evaluators.table_statistics import (
    accuracy_stats,
    paired_counts,
    table_row,
    within_tolerance,
)
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import check_keep, decoder_chunk, sample_solutions
from robossl_robots.local_solver import solve_local
from robossl_robots.robots import Robot

__all__ = ["METHODS", "Refinement"]
METHODS = ("ggik", "local+ggik", "local+random")


def _clock(device: torch.device) -> float:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    return time.perf_counter()


class Refinement:
    """Local-solver refinement from GGIK samples against random seeds (Table 4.4).

    Args:
        robots: robot names; None: the dataset's robots (all five for random-robot data).
        num_problems: goals per robot (2,000 per robot, 10,000 in all, in the dissertation).
        num_samples: GGIK samples drawn per goal (32).
        keep: solutions per goal for every method (32).
        local_iters: maximum solver iterations per seed.
        problems: ``"val"`` or ``"fresh"`` (see :mod:`.problems`).
        pos_tol_mm, rot_tol_deg: success thresholds (1 mm, 1 deg).
        max_graphs: graphs per decoder pass; a chunk holds ``max_graphs // num_samples`` goals.
        chunk_edges: node pairs per decoder pass (speed only); None: the calibrated chunk,
            measured before the first timed chunk where it never was.
    """

    needs = Needs(model=GGIK)
    caption = (
        "The local solver seeded by GGIK's samples against the same solver from random "
        "seeds, and GGIK alone, on the same goals (Table 4.4)."
    )
    headline = {
        "local_ggik/success_rate": "goals solved to 1 mm / 1 deg, solver from GGIK seeds",
        "local_random/success_rate": "the same from random seeds (baseline)",
        "local_ggik_vs_random/problems_ahead": "goals where GGIK seeds converge more solutions",
        "local_ggik_vs_random/problems_decided": "goals not tied (the sign test's n)",
        "local_ggik/ms_per_solution_mean": "time per solution, GGIK seeds [ms]",
        "local_random/ms_per_solution_mean": "time per solution, random seeds [ms]",
    }

    def __init__(
        self,
        robots: Sequence[str] | str | None = None,
        num_problems: PositiveInt = 2000,
        num_samples: PositiveInt = 32,
        keep: PositiveInt = 32,
        local_iters: NonNegativeInt = 100,
        problems: Source = "val",
        pos_tol_mm: NonNegativeFloat = 1.0,
        rot_tol_deg: NonNegativeFloat = 1.0,
        max_graphs: PositiveInt = 2048,
        chunk_edges: PositiveInt | None = None,
    ):
        check_keep(num_samples, keep)
        self.robots, self.num_problems, self.problems = named_robots(robots), num_problems, problems
        self.num_samples, self.keep, self.local_iters = num_samples, keep, local_iters
        self.tol = (float(pos_tol_mm), float(rot_tol_deg))
        self.max_graphs, self.chunk_edges = max_graphs, chunk_edges

    def _chunk(self, model, robot: Robot, goals: torch.Tensor, gen, device, chunk_edges) -> dict:
        """All three methods on one chunk: errors ``(G, keep)`` and ms per solution."""
        out = {}
        t0 = _clock(device)
        sol = sample_solutions(
            model, robot, goals, self.num_samples, self.keep, gen, chunk_edges=chunk_edges
        )
        t1 = _clock(device)
        ref = solve_local(robot, goals, sol.q, iters=self.local_iters)
        t2 = _clock(device)
        rnd = solve_local(robot, goals, None, self.local_iters, num_seeds=self.keep, generator=gen)
        t3 = _clock(device)
        per = 1000.0 / (goals.shape[0] * self.keep)
        out["ggik"] = (sol.pos_err, sol.rot_err, (t1 - t0) * per)
        out["local+ggik"] = (ref.pos_err, ref.rot_err, (t2 - t0) * per)
        out["local+random"] = (rnd.pos_err, rnd.rot_err, (t3 - t2) * per)
        return out

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``refinement.csv/.md`` (per robot and pooled); return the pooled rows."""
        model = ctx.model
        device = next(model.parameters()).device
        gen = generator(ctx)
        step = max(1, self.max_graphs // self.num_samples)
        pooled = {m: ([], [], []) for m in METHODS}
        rows = []
        robots = resolve_robots(ctx, self.robots)
        with progress(ctx, len(robots) * self.num_problems, "goals") as advance:
            for robot in robots:
                goals, _ = test_goals(ctx, robot, self.num_problems, self.problems, gen)
                mine = {m: ([], [], []) for m in METHODS}
                chunk_edges = decoder_chunk(model, robot, self.chunk_edges)  # not in the times
                for i in range(0, goals.shape[0], step):
                    chunk = goals[i : i + step]
                    for m, (pos, rot, ms) in self._chunk(
                        model, robot, chunk, gen, device, chunk_edges
                    ).items():
                        for acc in (mine[m], pooled[m]):
                            acc[0].append(pos)
                            acc[1].append(rot)
                            acc[2].append(ms)
                    advance(chunk.shape[0])
                if len(robots) > 1:
                    rows += [self._row(f"{robot.name}: {m}", *mine[m]) for m in METHODS]
        total = [self._row(m, *pooled[m]) for m in METHODS]
        rows += [dict(r, method=f"all: {r['method']}") for r in total] if len(robots) > 1 else total
        title = (
            f"{self.keep} solutions per goal: GGIK ({self.keep} of {self.num_samples} samples), "
            f"local solver (LM, {self.local_iters} iterations) from GGIK or random seeds "
            f"(Table 4.4 layout; ms per solution on {device}). Success: best solution within "
            f"{self.tol[0]:g} mm and {self.tol[1]:g} deg."
        )
        shown = [{k: v for k, v in r.items() if k != "_stats"} for r in rows]
        write_table(shown, ctx.output_dir, "refinement", title=title, float_format=".3f")
        self._plot(ctx, pooled, total)
        metrics = self._paired_goals(pooled)
        for r, m in zip(total, METHODS, strict=True):
            name = m.replace("+", "_")
            metrics.update({f"{name}/{k}": v for k, v in r["_stats"].items()})
            metrics[f"{name}/ms_per_solution_mean"] = r["ms_per_solution_mean"]
            metrics[f"{name}/ms_per_solution_std"] = r["ms_per_solution_std"]
        return metrics

    def _paired_goals(self, pooled: dict) -> dict[str, float]:
        """Per goal, whether the solver from GGIK's seeds converged more of its solutions than
        from random seeds: the counts of a sign test over goals (``local_ggik_vs_random/``)."""
        converged = {
            m: within_tolerance(torch.cat(pooled[m][0]), torch.cat(pooled[m][1]), *self.tol)
            .sum(1)
            .double()
            for m in ("local+ggik", "local+random")
        }
        # paired_counts ranks lower first: more converged solutions is better
        return paired_counts(
            -converged["local+ggik"], -converged["local+random"], "local_ggik_vs_random/"
        )

    def _plot(self, ctx, pooled: dict, total: list[dict]) -> None:
        """Per method: the best solution's position error per goal (log scale; the success
        threshold dashed) and the time per solution."""
        fig, axes = figures.new_figure(1, 2, panel=(3.8, 3.2))
        best = [
            torch.cat(pooled[m][0]).min(1).values.clamp_min(1e-7).numpy() * 1000 for m in METHODS
        ]
        left, right = axes[0]
        left.boxplot(best, showfliers=True, flierprops={"markersize": 2})
        left.set_xticks(range(1, len(METHODS) + 1), METHODS)
        left.set_yscale("log")
        left.axhline(self.tol[0], color="k", ls="--", lw=0.8, label=f"success: {self.tol[0]:g} mm")
        left.set(xlabel="method", ylabel="best solution's position error [mm]")
        left.legend(fontsize=7, frameon=False)
        ms = [r["ms_per_solution_mean"] for r in total]
        err = [r["ms_per_solution_std"] for r in total]
        right.bar(METHODS, ms, yerr=err, capsize=3, color=figures.colors(len(METHODS)))
        right.set(xlabel="method", ylabel="time per solution [ms]")
        goals = int(sum(r["problems"] for r in total) / len(total))
        fig.suptitle(f"{self.keep} solutions per goal, {goals} goals", fontsize=9)
        save_figure(ctx, fig, "refinement")

    def _row(self, label: str, pos: list, rot: list, ms: list) -> dict:
        stats = accuracy_stats(torch.cat(pos), torch.cat(rot), *self.tol)
        ms_t = torch.tensor(ms, dtype=torch.float64)
        std = float(ms_t.std()) if len(ms) > 1 else 0.0
        extra = {"problems": sum(p.shape[0] for p in pos)}
        row = table_row(label, stats, extra)
        row = {"method": row.pop("robot"), **row}
        row.update(ms_per_solution_mean=float(ms_t.mean()), ms_per_solution_std=std)
        return {**row, "_stats": stats}
