"""``pvp.placing``: placing success of a trained policy, Table 5.1 (section 5.4.2).

Each rollout starts where section 5.4.2's do: the robot has grasped an object in its goal
(the PvP pick: grasp under CCG and TR, retrieve to a clearance pose sampled around the fixed
one), so the object is held above the scene, away from the goal, in a state the policy has
not seen. The policy then acts from its stacked wrist frames through ``env.step`` until it
has commanded the gripper open for ``num_open`` steps in a row (the end of every
demonstration, eq 5.5) or ``max_steps`` ran out; the gripper is then opened in place, the
scene settles, and success is the task's own test on the simulator state
(``object_in_goal``: within 1.5 cm and 8 degrees). A failed pick is not a policy failure: it
is counted apart and the next seed is tried.
"""

from __future__ import annotations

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
from robossl.validation import PositiveInt
from robossl_pvp.collection import CollectionConfig, Collector
from robossl_pvp.policy import BCPolicy, FrameStack

__all__ = ["Placing", "check_scene_target", "frame_strip"]


def check_scene_target(simulator: SimulatorSpec, target: str) -> None:
    """Refuse a language target that no episode of ``simulator``'s task can answer to."""
    env = simulator()
    try:
        env.task.check_target(target)
    finally:
        env.close()


_OPEN = np.array([0, 0, 0, 0, 0, 0, 0.0])  # hold the pose, gripper open


def frame_strip(frames: list[np.ndarray], title: str, num: int = 8) -> Figure:
    """``num`` wrist frames evenly spaced over a rollout, first to last, in one row."""
    picks = np.linspace(0, len(frames) - 1, min(num, len(frames))).round().astype(int)
    fig = Figure(figsize=(1.3 * len(picks), 1.8), layout="constrained")
    axes = fig.subplots(1, len(picks), squeeze=False)[0]
    for ax, k in zip(axes, picks, strict=True):
        ax.imshow(frames[k])
        ax.set_title(f"t={k}", fontsize=7)
        ax.axis("off")
    fig.suptitle(title, fontsize=8)
    return fig


class Placing:
    """Success rate of the policy placing a grasped object from a clearance pose.

    Args:
        num_rollouts: policy rollouts (the dissertation used 20 or 30 per model).
        max_steps: policy steps of one rollout at 5 Hz (demonstrations take ~10-30).
        num_open: consecutive open-gripper commands that end a rollout (eq 5.5's N).
        max_pick_attempts: picks tried per rollout before the evaluator gives up.
        target: the language target of the pick ("plates", "blue plate", ...).
    """

    needs = Needs(model=BCPolicy, simulator=True)
    caption = "Placing by the trained BC policy from grasped clearance poses (Table 5.1)."
    headline = {
        "success_rate": "rollouts that placed the plate in the rack, fraction",
        "successes": "placed rollouts",
        "rollouts": "rollouts run",
    }

    def __init__(
        self,
        num_rollouts: PositiveInt = 30,
        max_steps: PositiveInt = 60,
        num_open: PositiveInt = 5,
        max_pick_attempts: PositiveInt = 4,
        target: str = "plates",
    ):
        self.num_rollouts, self.max_steps, self.num_open = num_rollouts, max_steps, num_open
        self.max_pick_attempts, self.target = max_pick_attempts, target

    def check_run(self, parts: RunParts) -> None:
        """The target must be one the run's scene can hold (checked before training)."""
        check_scene_target(parts.simulator, self.target)

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        """Write ``placing.csv/.md`` and frame strips of a success and a failure."""
        collector = Collector(ctx.simulator(), CollectionConfig(target=self.target))
        with progress(ctx, self.num_rollouts, "rollouts") as advance:
            rows, strips, pick_failures = self.rollouts(ctx.model, collector, rng(ctx), advance)
        write_table(rows, ctx.output_dir, "placing", title=self._title(rows), float_format=".3g")
        for success, frames in strips.items():
            name = "success" if success else "failure"
            save_figure(ctx, frame_strip(frames, f"{name} (wrist camera)"), f"rollout_{name}")
        successes = sum(row["success"] for row in rows)
        return {
            "success_rate": successes / len(rows),
            "successes": successes,
            "rollouts": len(rows),
            "pick_failures": pick_failures,
            "mean_steps": float(np.mean([row["steps"] for row in rows])),
        }

    def rollouts(
        self, model, collector: Collector, generator: np.random.Generator, advance=None
    ) -> tuple[list[dict], dict[bool, list], int]:
        """``num_rollouts`` rollouts of ``model`` from picks seeded by ``generator``.

        Returns the rows, the wrist frames of the first success and first failure (keyed by
        success), and the failed picks. Two calls with equally seeded generators start from
        the same picks, so the runs of one seed (Fig 5.8's multirun,
        ``experiment=pvp/data_efficiency``) score their models on the same states.

        Raises:
            ConfigError: no pick succeeded in ``max_pick_attempts * num_rollouts`` tries.
        """
        base = int(generator.integers(2**31))
        rows, strips, pick_failures, episode = [], {}, 0, 0
        while len(rows) < self.num_rollouts:
            if pick_failures >= self.max_pick_attempts * self.num_rollouts:
                break
            seed = episode_seed(base, episode)
            episode += 1
            picked = collector.pick(seed)
            if picked.cause is not None:
                pick_failures += 1
                continue
            row, frames = self._rollout(model, collector, picked.target)
            rows.append({"rollout": len(rows), "seed": seed, **row})
            strips.setdefault(row["success"], frames)
            if advance is not None:
                advance(1)
        if not rows:
            raise ConfigError(
                f"pvp.placing: no pick of {self.target!r} succeeded in {pick_failures} tries "
                f"(evaluators.<key>.target, or the simulator's objects)"
            )
        return rows, strips, pick_failures

    def _rollout(self, model, collector: Collector, target: str) -> tuple[dict, list]:
        """One policy rollout from the held state; the row and the wrist frames."""
        env, task = collector.env, collector.task
        stack, frames = FrameStack(), [collector.wrist_frame()]
        open_run, steps = 0, 0
        while steps < self.max_steps and open_run < self.num_open:
            action = model.act(stack.push(frames[-1])).detach().cpu().numpy().astype(np.float64)
            action[6] = float(action[6] >= 0.5)
            open_run = open_run + 1 if action[6] == 0.0 else 0
            frames.append(env.step(action).observation["wrist_rgb"])
            steps += 1
        for _ in range(self.num_open - open_run + 2):  # release in place and let it settle
            frames.append(env.step(_OPEN).observation["wrist_rgb"])
        pose, goal = task.object_pose(env.physics, target), self._goal(task, target)
        error = float(np.linalg.norm(pose[:3, 3] - goal[:3, 3]))
        angle = float(np.degrees(np.arccos(np.clip(pose[:3, 2] @ goal[:3, 2], -1.0, 1.0))))
        success = task.object_in_goal(env.physics, target)
        row = {"target": target, "success": success, "steps": steps, "error_cm": 100 * error}
        return {**row, "angle_deg": angle, "opened": open_run >= self.num_open}, frames

    @staticmethod
    def _goal(task, target: str) -> np.ndarray:
        return next(o.goal_pose for o in task.objects if o.name == target)

    def _title(self, rows: list[dict]) -> str:
        successes = sum(row["success"] for row in rows)
        return (
            f"PvP placing: {successes}/{len(rows)} rollouts placed the grasped object within "
            f"1.5 cm and 8 deg of its goal (Table 5.1); {self.max_steps} policy steps at most."
        )
