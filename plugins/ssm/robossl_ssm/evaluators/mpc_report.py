"""What the MPC experiments report: their tables, metrics and figures (Figs. 3.10-3.11).

Kept apart from the closed loop (:mod:`robossl_ssm.evaluators.mpc_tracking`), which only
produces the episodes' rows and traces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robossl import figures
from robossl.evaluation import save_figure, write_table
from robossl_ssm.evaluators.mpc_protocols import Protocol

__all__ = ["DIAGNOSTICS", "MPCReport", "finite_mean"]

DIAGNOSTICS = (
    "final_error",
    "tail_error",
    "latent_dev",
    "alpha_occluded",
    "alpha_clean",
    "goal_dist_start",
    "goal_dist_end",
    "planned_goal_dist",
    "qp_goal_dist",
    "drift_goal_dist",
    "converged",
    "stalled",
    "saturation",
    "model_se",
    "static_se",
)


def finite_mean(values) -> float:
    """The mean of the finite values (NaN when there are none)."""
    values = [v for v in values if np.isfinite(v)]
    return float(np.mean(values)) if values else float("nan")


@dataclass(frozen=True)
class MPCReport:
    """The report of one MPC run: ``weightings`` as ``(label, flag)`` pairs, its protocols,
    the joint columns scored, the number of trials and the planner (as its rows name it)."""

    weightings: Sequence[tuple[str, object]]
    protocols: Sequence[Protocol]
    joints: Sequence[int]
    trials: int
    planner: str

    def joint_keys(self) -> list[str]:
        return [f"cost_joint{j}" for j in self.joints]

    def write(self, ctx, rows, traces, q_goal, zero) -> dict[str, float]:
        """Tables ``episodes`` and ``summary``, the figures, and the metrics of a run.

        ``rows``: one dict per episode; ``traces[(weighting, setting, trial)]``: the joint
        trace of its first repeat and its obstructed steps; ``zero``: per trial, the per-joint
        cost and final error of ``u = 0``.
        """
        zero_rows = [
            {
                **dict.fromkeys(rows[0], float("nan")),
                "weighting": "zero_control",
                "planner": "none (u = 0)",
                "setting": "-",
                "trial": trial,
                "cost": float(cost.sum()),
                **{k: float(c) for k, c in zip(self.joint_keys(), cost, strict=True)},
                "final_error": final,
            }
            for trial, (cost, final) in enumerate(zero)
        ]
        write_table(rows + zero_rows, ctx.output_dir, "episodes")
        zero_cost = [r["cost"] for r in zero_rows]
        metrics, summary = {}, []
        for label, _ in self.weightings:
            mine = [r for r in rows if r["weighting"] == label]
            metrics[f"{label}/cost"] = float(np.mean([r["cost"] for r in mine]))
            for protocol in self.protocols:
                name = protocol.name
                sel = [r for r in mine if r["setting"] == name]
                costs = [r["cost"] for r in sel]
                metrics[f"{label}/{name}/cost"] = float(np.mean(costs))
                row = {
                    "weighting": label,
                    "planner": self.planner,
                    "setting": name,
                    "mean": float(np.mean(costs)),
                    "std": float(np.std(costs)),
                    "episodes": len(sel),
                    # paired with the do-nothing bar of the same trial
                    "beats_zero": float(np.mean([r["cost"] < zero_cost[r["trial"]] for r in sel])),
                }
                metrics[f"{label}/{name}/beats_zero"] = row["beats_zero"]
                metrics[f"{label}/{name}/episodes"] = float(len(sel))  # beats_zero's trials
                for diag in [*self.joint_keys(), *DIAGNOSTICS]:
                    row[diag] = finite_mean([r[diag] for r in sel])
                    metrics[f"{label}/{name}/{diag}"] = row[diag]
                summary.append(row)
        final = float(np.mean([f for _, f in zero]))
        zero = np.stack([c for c, _ in zero])
        metrics["zero_control/cost"] = float(zero.sum(1).mean())
        metrics["zero_control/final_error"] = final
        summary.append(
            {
                "weighting": "zero_control",
                "planner": "none (u = 0)",
                "setting": "-",
                "mean": float(zero.sum(1).mean()),
                "std": float(zero.sum(1).std()),
                "episodes": len(zero),
                **{k: float(c) for k, c in zip(self.joint_keys(), zero.mean(0), strict=True)},
                **dict.fromkeys(DIAGNOSTICS, float("nan")),
                "final_error": final,
            }
        )
        write_table(summary, ctx.output_dir, "summary")
        self._plot_costs(ctx, summary)
        self._plot_traces(ctx, traces, q_goal)
        alternating = [p for p in self.protocols if p.pattern is not None]
        if alternating:
            self._plot_joint_space(ctx, traces, q_goal, alternating[0].name)
        return metrics

    def _plot_costs(self, ctx, summary) -> None:
        names = [p.name for p in self.protocols]
        fig, axes = figures.new_figure(1, 1, panel=(1.3 * len(names) + 2.4, 3.2))
        ax = axes[0, 0]
        width = 0.8 / len(self.weightings)
        palette = figures.colors(len(self.weightings))
        for i, ((label, _), color) in enumerate(zip(self.weightings, palette, strict=True)):
            rows = {r["setting"]: r for r in summary if r["weighting"] == label}
            x = np.arange(len(names)) + i * width
            ax.bar(
                x,
                [rows[n]["mean"] for n in names],
                width,
                label=label,
                yerr=[rows[n]["std"] for n in names],
                capsize=3,
                color=color,
            )
        zero = [r["mean"] for r in summary if r["weighting"] == "zero_control"]
        if zero:
            ax.axhline(zero[0], color="k", ls=":", lw=1, label="u = 0 throughout (baseline)")
        ax.set_xticks(np.arange(len(names)) + 0.4 - width / 2, names)
        ax.set(xlabel="obstruction setting", ylabel="tracking cost (sum over steps)")
        figures.legend(ax, title="weighting")
        save_figure(ctx, fig, "costs", dpi=100)

    def _plot_traces(self, ctx, traces, q_goal) -> None:
        """Joint trajectories of trial 0 in the last Fig. 3.10 setting, one panel per joint;
        grey: the obstructed steps."""
        joints = len(q_goal)
        fig, axes = figures.new_figure(joints, 1, panel=(6.0, 2.4), sharex=True)
        fixed = [p.name for p in self.protocols if p.pattern is None]
        last = fixed[-1] if fixed else self.protocols[-1].name
        palette = dict(
            zip([w for w, _ in self.weightings], figures.colors(len(self.weightings)), strict=True)
        )
        for j, ax in enumerate(axes[:, 0]):
            for (label, name, trial), (trace, occ) in traces.items():
                if name == last and trial == 0:
                    ax.plot(trace[:, j], label=label, color=palette[label])
                    if label == self.weightings[0][0]:
                        for k in occ:
                            ax.axvspan(k - 0.5, k + 0.5, color="grey", alpha=0.15)
            ax.axhline(q_goal[j], color="k", ls="--", lw=0.8, label="goal")
            ax.set_ylabel(f"joint {self.joints[j]} angle [rad]")
            figures.integer_axis(ax, "x")
            figures.mark_identical(ax)
        axes[-1, 0].set_xlabel("control step")
        axes[0, 0].set_title(f"{last}, trial 0 (grey: obstructed frames)")
        figures.figure_legend(fig, axes[0, 0], title="weighting")
        save_figure(ctx, fig, "trajectory", dpi=100)

    def _plot_joint_space(self, ctx, traces, q_goal, name: str) -> None:
        """Fig. 3.11: joint-space trajectories of the first four trials under the alternating
        protocol, with and without the weighting; the goal is the black cross."""
        trials = min(self.trials, 4)
        fig, axes = figures.new_figure(1, trials, panel=(3.2, 3.2))
        palette = figures.colors(len(self.weightings))
        two_joints = len(q_goal) > 1
        for trial, ax in enumerate(axes[0]):
            for (label, _), color in zip(self.weightings, palette, strict=True):
                trace, occ = traces[(label, name, trial)]
                xy = trace[:, :2] if two_joints else np.c_[np.arange(len(trace)), trace]
                ax.plot(xy[:, 0], xy[:, 1], ".-", ms=3, lw=1, label=label, color=color)
                ax.plot(xy[occ, 0], xy[occ, 1], "x", color=color, ms=4)
            if two_joints:
                ax.plot(q_goal[0], q_goal[1], "k+", ms=12, mew=2, label="goal")
                ax.set_xlabel(f"joint {self.joints[0]} angle [rad]")
                ax.set_ylabel(f"joint {self.joints[1]} angle [rad]")
            else:
                ax.axhline(q_goal[0], color="k", ls="--", lw=0.8, label="goal")
                ax.set_xlabel("control step")
                ax.set_ylabel(f"joint {self.joints[0]} angle [rad]")
                figures.integer_axis(ax, "x")
            ax.set_title(f"trial {trial}")
        figures.figure_legend(fig, axes[0, 0], title="weighting")
        fig.suptitle(f"{name}: x = obstructed frame", fontsize=9)
        save_figure(ctx, fig, "alternating", dpi=100)
