"""``pvp.placing``: placing success of a trained policy, Table 5.1 (section 5.4.2).

Each rollout starts where section 5.4.2's do: the robot has grasped an object in its goal
(the PvP pick: grasp under CCG and TR, retrieve to a clearance pose sampled around the fixed
one, as the run's demonstrations were picked: :func:`pick_config`), so the object is held
above the scene, away from the goal. ``starts="heldout"`` draws those picks from the run's
seed, states no demonstration started from; ``starts="train"`` uses the training
demonstrations' own episode seeds, so a policy that learned its data replays them (the
learning check of issue 20).

The policy acts from its stacked wrist frames through ``env.step`` until it has commanded
the gripper open for ``num_open`` steps in a row (the end of every demonstration, eq 5.5);
the scene then settles with the gripper open and success is the task's own test on the
simulator state (``object_in_goal``: within 1.5 cm and 8 degrees). A policy that has not
released the object after ``max_steps`` is not helped: it failed (``timed_out``), and the
error is measured with the object still in the hand. A failed pick is not a policy failure:
it is counted apart (``pick_failures``) and the next seed is tried.

Besides success, each row says where a rollout went wrong: the step the policy first
commanded the gripper open against the step the expert would (the reversal of this very
pick's retrieval, ``PickResult.expert``), and the mean per-step difference between the
policy's moves and the expert's over the steps both made.
"""

from __future__ import annotations

import dataclasses
import textwrap
from typing import Literal

import numpy as np
from matplotlib.figure import Figure

from robossl.errors import ConfigError
from robossl.evaluation import (
    EvalContext,
    Needs,
    RunParts,
    progress,
    rng,
    save_figure,
    write_table,
)
from robossl.sim import SimulatorSpec, episode_seed
from robossl.stats import binomial_interval
from robossl.validation import PositiveInt
from robossl_pvp.baselines import MeanTrajectory, ReversalOracle
from robossl_pvp.collection import CollectionConfig, Collector
from robossl_pvp.policy import BCPolicy, FrameStack

__all__ = [
    "Placing",
    "action_diagnostics",
    "check_scene_target",
    "frame_strip",
    "pick_config",
    "summary",
]


def pick_config(datamodule, target: str) -> CollectionConfig:
    """How a placing start is picked: as the run's demonstrations were (grasping, pace and
    shape of the retrieval), without their noise, for ``target``; the defaults when the run
    has no PvP demonstrations."""
    config = getattr(datamodule, "config", None)
    if not isinstance(config, CollectionConfig):
        return CollectionConfig(target=target)
    return dataclasses.replace(config, target=target, noise=False)


def check_scene_target(simulator: SimulatorSpec, target: str) -> None:
    """Refuse a language target that no episode of ``simulator``'s task can answer to."""
    env = simulator()
    try:
        env.task.check_target(target)
    finally:
        env.close()


_OPEN = np.array([0, 0, 0, 0, 0, 0, 0.0])  # hold the pose, gripper open


def frame_strip(
    frames: list[np.ndarray], title: str, num: int = 8, steps: int | None = None
) -> Figure:
    """``num`` wrist frames evenly spaced over a rollout, first to last, in one row.

    Frame ``t`` is the view before policy step ``t``; with ``steps`` (the policy's steps),
    frames past it are labelled as the settling after the release, not as policy steps.
    """
    picks = np.linspace(0, len(frames) - 1, min(num, len(frames))).round().astype(int)
    fig = Figure(figsize=(1.3 * len(picks), 1.8), layout="constrained")
    axes = fig.subplots(1, len(picks), squeeze=False)[0]
    for ax, k in zip(axes, picks, strict=True):
        ax.imshow(frames[k])
        settling = steps is not None and k > steps
        ax.set_title(f"released +{k - steps}" if settling else f"t={k}", fontsize=7)
        ax.axis("off")
    fig.suptitle(textwrap.fill(title, width=max(24, 16 * len(picks))), fontsize=8)
    return fig


def first_open(actions: np.ndarray) -> int:
    """The first step whose gripper command is open (0), or -1 if none is."""
    opened = np.flatnonzero(actions[:, 6] < 0.5) if len(actions) else []
    return int(opened[0]) if len(opened) else -1


def action_diagnostics(actions: np.ndarray, expert: np.ndarray) -> dict[str, float]:
    """How a rollout's actions differ from the expert's of the same pick, step by step.

    ``open_step`` and ``expert_open_step`` are the first open-gripper steps; the move errors
    are the mean norm of the translation (cm) and rotation-vector (deg) differences over
    the steps both made before either opened.
    """
    actions = actions.reshape(-1, 7)
    own, theirs = first_open(actions), first_open(expert)
    moves = min(len(actions), len(expert))
    for opened in (own, theirs):
        moves = min(moves, opened) if opened >= 0 else moves
    diff = actions[:moves, :6] - expert[:moves, :6]
    return {
        "open_step": own,
        "expert_open_step": theirs,
        "move_error_cm": 100 * float(np.linalg.norm(diff[:, :3], axis=1).mean())
        if moves
        else np.nan,
        "move_error_deg": float(np.degrees(np.linalg.norm(diff[:, 3:], axis=1)).mean())
        if moves
        else np.nan,
    }


def summary(rows: list[dict], pick_failures: int) -> dict[str, float]:
    """The evaluator's metrics: success rate with its exact binomial 95 % interval, the
    rollouts that never released, failed picks, and the gripper timing against the expert's."""
    successes = sum(bool(row["success"]) for row in rows)
    low, high = binomial_interval(successes, len(rows))
    timing = [row["open_step"] - row["expert_open_step"] for row in rows if row["open_step"] >= 0]
    return {
        "success_rate": successes / len(rows),
        "success_ci_low": low,
        "success_ci_high": high,
        "successes": successes,
        "rollouts": len(rows),
        "timed_out": sum(bool(row["timed_out"]) for row in rows),
        "pick_failures": pick_failures,
        "mean_steps": float(np.mean([row["steps"] for row in rows])),
        "mean_open_delay": float(np.mean(timing)) if timing else np.nan,
        "mean_move_error_cm": float(np.nanmean([row["move_error_cm"] for row in rows])),
    }


class Placing:
    """Success rate of the policy placing a grasped object from a clearance pose.

    Args:
        num_rollouts: policy rollouts (the dissertation used 20 or 30 per model).
        max_steps: policy steps of one rollout at 5 Hz (demonstrations take ~10-30).
        num_open: consecutive open-gripper commands that end a rollout (eq 5.5's N).
        max_pick_attempts: picks tried per rollout before the evaluator gives up.
        target: the language target of the pick ("plates", "blue plate", ...).
        starts: ``heldout`` (picks drawn from the run seed) or ``train`` (the training
            demonstrations' own start states; ``num_rollouts`` of them at most).
    """

    needs = Needs(model=(BCPolicy, MeanTrajectory, ReversalOracle), simulator=True)
    caption = (
        "Placing by the run's policy (the BC policy, the no-vision mean-trajectory "
        "baseline, or the reversal oracle, which replays the pick's own retrieval) from "
        "grasped clearance poses; a rollout that never releases fails (Table 5.1)."
    )
    headline = {
        "success_rate": "rollouts that placed the object in its goal, fraction",
        "success_ci_low": "exact binomial 95 % interval, low end",
        "success_ci_high": "exact binomial 95 % interval, high end",
        "rollouts": "rollouts run",
        "timed_out": "rollouts that never released",
    }

    def __init__(
        self,
        num_rollouts: PositiveInt = 30,
        max_steps: PositiveInt = 60,
        num_open: PositiveInt = 5,
        max_pick_attempts: PositiveInt = 4,
        target: str = "plates",
        starts: Literal["heldout", "train"] = "heldout",
    ):
        self.num_rollouts, self.max_steps, self.num_open = num_rollouts, max_steps, num_open
        self.max_pick_attempts, self.target, self.starts = max_pick_attempts, target, starts

    def check_run(self, parts: RunParts) -> None:
        """The target must be one the run's scene can hold (checked before training), and
        ``starts=train`` needs the demonstrations' seeds."""
        check_scene_target(parts.simulator, self.target)
        if self.starts == "train" and not hasattr(parts.datamodule, "train_seeds"):
            raise ConfigError(
                "evaluators.pvp.placing.starts=train replays the training demonstrations' start "
                "states, so it needs dataset=pvp_demos; use starts=heldout without one."
            )

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        """Write ``placing.csv/.md`` and frame strips of a success and a failure."""
        collector = Collector(ctx.simulator(), pick_config(ctx.datamodule, self.target))
        seeds = (
            ctx.datamodule.train_seeds()[: self.num_rollouts] if self.starts == "train" else None
        )
        total = self.num_rollouts if seeds is None else len(seeds)
        with progress(ctx, total, "rollouts") as advance:
            rows, strips, pick_failures = self.rollouts(
                ctx.model, collector, rng(ctx), seeds, advance
            )
        write_table(rows, ctx.output_dir, "placing", title=self._title(rows), float_format=".3g")
        for success, (row, frames) in strips.items():
            name = "success" if success else "failure"
            title = (
                f"{name}: rollout {row['rollout']}, {row['target']}, {row['steps']} policy "
                f"steps, ended {row['error_cm']:.1f} cm / {row['angle_deg']:.0f} deg from its "
                f"goal{' (never released)' if row['timed_out'] else ''} (wrist camera)"
            )
            figure = frame_strip(frames, title, steps=row["steps"])
            save_figure(ctx, figure, f"rollout_{name}")
        return summary(rows, pick_failures)

    def rollouts(
        self,
        model,
        collector: Collector,
        generator: np.random.Generator,
        seeds: list[int] | None = None,
        advance=None,
    ) -> tuple[list[dict], dict[bool, list], int]:
        """``num_rollouts`` rollouts of ``model`` from picks seeded by ``generator`` (or
        from exactly the episode seeds ``seeds``, one rollout each).

        Returns the rows, the row and wrist frames of the first success and first failure
        (keyed by success), and the failed picks. Two calls with equally seeded generators
        start from the same picks, so the runs of one seed (Fig 5.8's multirun,
        ``experiment=pvp/data_efficiency``) score their models on the same states.

        Raises:
            ConfigError: no pick succeeded in ``max_pick_attempts * num_rollouts`` tries.
        """
        base = int(generator.integers(2**31))
        wanted = self.num_rollouts if seeds is None else len(seeds)
        rows, strips, pick_failures, episode = [], {}, 0, 0
        while len(rows) < wanted:
            if pick_failures >= self.max_pick_attempts * self.num_rollouts:
                break
            if seeds is not None and episode >= len(seeds):
                break
            seed = episode_seed(base, episode) if seeds is None else seeds[episode]
            episode += 1
            picked = collector.pick(seed)
            if picked.cause is not None:
                pick_failures += 1
                continue
            row, frames = self._rollout(model, collector, picked)
            rows.append({"rollout": len(rows), "seed": seed, **row})
            strips.setdefault(row["success"], (rows[-1], frames))
            if advance is not None:
                advance(1)
        if not rows:
            raise ConfigError(
                f"pvp.placing: no pick of {self.target!r} succeeded in {pick_failures} tries "
                f"(evaluators.pvp.placing.target, or the simulator's objects)"
            )
        return rows, strips, pick_failures

    def _rollout(self, model, collector: Collector, picked) -> tuple[dict, list]:
        """One policy rollout from the held state; the row and the wrist frames."""
        env, task, target = collector.env, collector.task, picked.target
        stack, frames, actions = FrameStack(), [collector.wrist_frame()], []
        model.start_rollout(picked)
        open_run = 0
        while len(actions) < self.max_steps and open_run < self.num_open:
            action = model.act(stack.push(frames[-1])).detach().cpu().numpy().astype(np.float64)
            action[6] = float(action[6] >= 0.5)
            open_run = open_run + 1 if action[6] == 0.0 else 0
            actions.append(action)
            frames.append(env.step(action).observation["wrist_rgb"])
        released = open_run >= self.num_open
        if released:
            for _ in range(2):  # let the released object settle
                frames.append(env.step(_OPEN).observation["wrist_rgb"])
        pose, goal = task.object_pose(env.physics, target), self._goal(task, target)
        error = float(np.linalg.norm(pose[:3, 3] - goal[:3, 3]))
        angle = float(np.degrees(np.arccos(np.clip(pose[:3, 2] @ goal[:3, 2], -1.0, 1.0))))
        row = {
            "target": target,
            "success": released and task.object_in_goal(env.physics, target),
            "timed_out": not released,
            "steps": len(actions),
            "error_cm": 100 * error,
            "angle_deg": angle,
            **action_diagnostics(np.array(actions), picked.expert),
        }
        return row, frames

    @staticmethod
    def _goal(task, target: str) -> np.ndarray:
        return next(o.goal_pose for o in task.objects if o.name == target)

    def _title(self, rows: list[dict]) -> str:
        successes = sum(row["success"] for row in rows)
        return (
            f"PvP placing: {successes}/{len(rows)} rollouts placed the grasped object within "
            f"1.5 cm and 8 deg of its goal (Table 5.1); {self.max_steps} policy steps at most."
        )
