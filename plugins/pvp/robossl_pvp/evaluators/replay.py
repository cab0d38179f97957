"""``pvp.replay``: the demonstrations' own actions played open loop from their start states.

Before a policy is blamed for not placing, the data must place: a demonstration's recorded
actions, replayed through ``env.step`` from the pick its episode seed starts from, have to
put the object back in its goal (issue 20, section 2a). If they do not, the demonstrations
or the controller are wrong, and no policy trained on them can be expected to place.

The start state is rebuilt from the demonstration's episode seed (``Collector.pick``), and
its first wrist frame is compared with the recorded one, so a start that differs is seen,
not assumed away. Noise-augmented demonstrations record corrections, not the commands the
robot executed (:mod:`robossl_pvp.noise`), so replaying them open loop does not retrace the
episode; the evaluator reports them all the same, and the write-up reads them apart.
"""

from __future__ import annotations

import numpy as np

from robossl import figures
from robossl.evaluation import EvalContext, Needs, RunParts, save_figure, track, write_table
from robossl.stats import binomial_interval
from robossl.validation import PositiveInt
from robossl_pvp.collection import Collector
from robossl_pvp.dataset import PvPDemos
from robossl_pvp.evaluators.placing import check_scene_target, pick_config

__all__ = ["Replay"]

_SETTLE = np.array([0, 0, 0, 0, 0, 0, 0.0])


class Replay:
    """Open-loop replay of up to ``num_demos`` training demonstrations.

    Args:
        num_demos: demonstrations replayed (the first of the training split).
        target: the pick's language target (the dataset's).
    """

    needs = Needs(datamodule=PvPDemos, simulator=True)
    caption = (
        "Training demonstrations' recorded actions replayed open loop from their own start "
        "states: whether the data itself places (a check of the data, not of a policy)."
    )
    headline = {
        "placed_rate": "replays that put the object in its goal, fraction",
        "placed_ci_low": "exact binomial 95 % interval, low end",
        "placed_ci_high": "exact binomial 95 % interval, high end",
        "replays": "demonstrations replayed",
        "max_start_pixel_diff": "largest mean wrist-frame difference at the start [0-255]",
    }

    def __init__(self, num_demos: PositiveInt = 8, target: str = "plates"):
        self.num_demos, self.target = num_demos, target

    def check_run(self, parts: RunParts) -> None:
        """The target must be one the run's scene can hold."""
        check_scene_target(parts.simulator, self.target)

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        """Write ``replay.csv/.md``; return the share of replays that placed."""
        data = ctx.datamodule
        collector = Collector(ctx.simulator(), pick_config(data, self.target))
        indices = data.demo_file.mask("train")[: self.num_demos]
        rows = [
            self._replay(collector, data.demo_file.episode(i, ["wrist_rgb"]), i)
            for i in track(ctx, list(indices), "demos")
        ]
        title = (
            f"Open-loop replay of {len(rows)} demonstrations' recorded actions from their own "
            f"start states: {sum(r['placed'] for r in rows)} placed."
        )
        write_table(rows, ctx.output_dir, "replay", title=title, float_format=".3g")
        save_figure(ctx, replay_figure(rows), "replay")
        placed = sum(bool(r["placed"]) for r in rows)
        low, high = binomial_interval(placed, len(rows))
        return {
            "placed_rate": placed / len(rows),
            "placed": placed,
            "replays": len(rows),
            "placed_ci_low": low,
            "placed_ci_high": high,
            "max_start_pixel_diff": float(max(r["start_pixel_diff"] for r in rows)),
        }

    def _replay(self, collector: Collector, episode, index: int) -> dict:
        seed = int(episode.attrs["seed"])
        picked = collector.pick(seed)
        row = {"demo": index, "seed": seed, "target": picked.target, "pick": picked.cause or "ok"}
        if picked.cause is not None:
            return {**row, "placed": False, "start_pixel_diff": np.nan, "error_cm": np.nan}
        env, task = collector.env, collector.task
        first = collector.wrist_frame().astype(np.float64)
        diff = float(np.abs(first - episode.obs["wrist_rgb"][0]).mean())
        for action in episode.actions:
            env.step(np.asarray(action, np.float64))
        for _ in range(2):
            env.step(_SETTLE)
        pose = task.object_pose(env.physics, picked.target)
        goal = next(o.goal_pose for o in task.objects if o.name == picked.target)
        error = 100 * float(np.linalg.norm(pose[:3, 3] - goal[:3, 3]))
        placed = task.object_in_goal(env.physics, picked.target)
        return {**row, "placed": placed, "start_pixel_diff": diff, "error_cm": error}


def replay_figure(rows: list[dict]):
    """Each replay's final distance of the object from its goal, placed and not placed in
    their own colours (a failed pick has no bar and is named on the axis)."""
    fig, axes = figures.new_figure(1, 1, panel=(max(3.6, 0.5 * len(rows) + 1.5), 3.2))
    ax = axes[0, 0]
    placed_colour, missed_colour = figures.colors(2)
    names = [f"{r['demo']}" if r["pick"] == "ok" else f"{r['demo']} ({r['pick']})" for r in rows]
    for outcome, colour in (("placed", placed_colour), ("not placed", missed_colour)):
        chosen = [i for i, r in enumerate(rows) if bool(r["placed"]) == (outcome == "placed")]
        if chosen:
            errors = [0.0 if np.isnan(rows[i]["error_cm"]) else rows[i]["error_cm"] for i in chosen]
            ax.bar([names[i] for i in chosen], errors, color=colour, label=outcome)
    ax.set_xticks(range(len(names)), names)
    ax.set(xlabel="demonstration", ylabel="object's final distance from its goal [cm]")
    placed = sum(bool(r["placed"]) for r in rows)
    figures.fit_title(ax, f"Open-loop replay of the demonstrations: {placed} of {len(rows)} placed")
    figures.legend(ax)
    return fig
