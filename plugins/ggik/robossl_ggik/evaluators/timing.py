"""Time to sample IK solutions vs the number of samples and the DOF, Fig 4.7 (section 4.8.4).

For each DOF a robot is drawn by Algorithm 2 (graphs of 2 DOF + 4 nodes; the network runs on
any size) and one reachable goal; Algorithm 1 (partial graph, prior, decoder, joint recovery,
FK, selection) is timed end to end for ``N`` samples, ``repeats`` times after ``warmup`` runs,
on the model's device (CUDA is synchronised before each clock read). The figure shows the
mean with a 95% confidence interval of the mean (normal approximation).
"""

from __future__ import annotations

import functools
import math
import time

import torch
from matplotlib.figure import Figure

from robossl.evaluation import Needs, generator, save_figure, track, write_table
from robossl.validation import NonNegativeInt, PositiveInt
from robossl_ggik.arguments import DOFs, PositiveInts
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import decoder_chunk
from robossl_ggik.solver import solve
from robossl_robots import robots as robots_mod

__all__ = ["Timing", "time_call"]


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_call(fn, repeats: int, warmup: int, device: torch.device) -> list[float]:
    """Wall-clock milliseconds of ``fn()`` for ``repeats`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        _sync(device)
        start = time.perf_counter()
        fn()
        _sync(device)
        out.append((time.perf_counter() - start) * 1000.0)
    return out


class Timing:
    """Sampling time against the number of samples and the robot's DOF (Fig 4.7).

    Args:
        samples: numbers of samples ``N`` per goal (1 ... 1024).
        dofs: robot sizes (6 ... 36), one Algorithm-2 robot each.
        repeats: timed runs per point.
        warmup: untimed runs per point before them.
        max_graphs: graphs per decoder pass (larger N runs in several passes).
        chunk_edges: node pairs per decoder pass; None: the calibrated chunk, measured
            before the first timed call where it never was.
    """

    caption = "Wall time of Algorithm 1 for one goal by samples and robot size (Fig. 4.7)."
    headline = {"n*/ms_mean": "mean time per goal at that many samples [ms]"}
    needs = Needs(model=GGIK)

    def __init__(
        self,
        samples: PositiveInts = (1, 4, 16, 64, 256, 1024),
        dofs: DOFs = (6, 12, 18, 24, 30, 36),
        repeats: PositiveInt = 5,
        warmup: NonNegativeInt = 1,
        max_graphs: PositiveInt = 1024,
        chunk_edges: PositiveInt | None = None,
    ):
        self.samples, self.dofs = [int(n) for n in samples], [int(d) for d in dofs]
        self.repeats, self.warmup, self.max_graphs = repeats, warmup, max_graphs
        self.chunk_edges = chunk_edges

    def __call__(self, ctx) -> dict[str, float]:
        """Write ``timing.csv/.md`` and ``timing.png``; return ms per point and per sample."""
        model = ctx.model
        device = next(model.parameters()).device
        gen = generator(ctx)
        rows, metrics = [], {}
        for dof in track(ctx, self.dofs, "robots"):
            robot = robots_mod.random(dof, gen)
            goal = robot.fk(robot.sample(1, gen))
            chunk_edges = decoder_chunk(model, robot, self.chunk_edges)  # not in the times
            for n in self.samples:
                run = functools.partial(
                    solve,
                    robot,
                    goal,
                    n,
                    n,
                    model=model,
                    generator=gen,
                    max_graphs=self.max_graphs,
                    chunk_edges=chunk_edges,
                )
                ms = torch.tensor(
                    time_call(run, self.repeats, self.warmup, device), dtype=torch.float64
                )
                mean = float(ms.mean())
                half = 1.96 * float(ms.std()) / math.sqrt(len(ms)) if len(ms) > 1 else 0.0
                rows.append(
                    {
                        "dof": dof,
                        "samples": n,
                        "ms_mean": mean,
                        "ms_ci95_low": mean - half,
                        "ms_ci95_high": mean + half,
                        "ms_median": float(ms.median()),
                        "ms_per_sample": mean / n,
                    }
                )
                metrics[f"dof{dof}/n{n}/ms"] = mean
        for n in self.samples:
            mine = [r["ms_mean"] for r in rows if r["samples"] == n]
            metrics[f"n{n}/ms_mean"] = sum(mine) / len(mine)
        title = (
            f"Time of Algorithm 1 for one goal on {device} ({torch.get_num_threads()} CPU "
            f"threads), {self.repeats} runs after {self.warmup} warm-up (Fig 4.7)."
        )
        write_table(rows, ctx.output_dir, "timing", title=title, float_format=".3f")
        self._plot(ctx, rows, device)
        return metrics

    def _plot(self, ctx, rows: list[dict], device: torch.device) -> None:
        fig = Figure(figsize=(5.0, 3.4), layout="constrained")
        ax = fig.subplots()
        for dof in self.dofs:
            mine = [r for r in rows if r["dof"] == dof]
            x = [r["samples"] for r in mine]
            ax.plot(x, [r["ms_mean"] for r in mine], marker="o", ms=3, label=f"{dof} DOF")
            low = [r["ms_ci95_low"] for r in mine]
            ax.fill_between(x, low, [r["ms_ci95_high"] for r in mine], alpha=0.2)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("samples per goal")
        ax.set_ylabel("time [ms]")
        ax.set_title(f"GGIK sampling time ({device})", fontsize=9)
        ax.legend(fontsize=7)
        save_figure(ctx, fig, "timing")
