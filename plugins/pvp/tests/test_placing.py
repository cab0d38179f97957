"""What ``pvp.placing`` and ``pvp.replay`` measure, and the learning check of issue 20.

On the real dish-rack simulator: a scripted policy that never opens the gripper is not
helped to release at ``max_steps`` (it fails, ``timed_out``, object still held), and the
expert's own actions of a pick place it. Through the real CLI: two demonstrations replay
open loop from their start states, a BC policy trained on them replays them closed loop, and
the time-indexed mean-trajectory baseline runs through the same evaluator.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_pvp.baselines import MeanTrajectory, ReversalOracle, step_means
from robossl_pvp.collection import CollectionConfig, Collector
from robossl_pvp.evaluators.placing import Placing, action_diagnostics, summary
from robossl_pvp.tasks import make_dish_rack


class Scripted:
    """A policy that plays fixed actions, one per call (a test double of the policy only)."""

    def __init__(self, actions):
        self.actions, self.step = np.asarray(actions, np.float32), 0

    def start_rollout(self, pick=None):
        self.step = 0

    def act(self, frames):
        action = self.actions[min(self.step, len(self.actions) - 1)]
        self.step += 1
        return torch.from_numpy(action.copy())


@pytest.fixture(scope="module")
def collector():
    env = make_dish_rack(num_plates=3, image_size=32)
    yield Collector(env, CollectionConfig())
    env.close()


def _picked(collector, seed=4):
    for k in range(seed, seed + 6):
        picked = collector.pick(k)
        if picked.cause is None:
            return picked
    raise AssertionError("no pick succeeded in 6 seeds")


def test_a_policy_that_never_opens_fails_and_is_not_released_for(collector):
    picked = _picked(collector)
    hold = Scripted([[0, 0, 0, 0, 0, 0, 1.0]])
    row, frames = Placing(max_steps=3)._rollout(hold, collector, picked)
    assert row["timed_out"] and not row["success"] and row["steps"] == 3
    assert row["open_step"] == -1 and len(frames) == 4  # no settling steps were added
    # still held: the object is where the hand holds it, far above its goal
    assert row["error_cm"] > 5 and collector.task.tactile(collector.env.physics).forces.min() > 0


def test_the_reversal_oracle_plays_the_picks_own_expert_actions_and_places(collector):
    picked = _picked(collector)
    expert = picked.expert
    assert expert.shape[1] == 7 and (expert[-5:, 6] == 0).all() and (expert[:-5, 6] == 1).all()
    oracle = ReversalOracle()
    row, _ = Placing(max_steps=len(expert) + 5)._rollout(oracle, collector, picked)
    assert row["success"] and not row["timed_out"], row
    assert row["open_step"] == row["expert_open_step"] == len(expert) - 5
    assert row["move_error_cm"] == pytest.approx(0.0, abs=1e-4)
    with pytest.raises(ConfigError, match="hands it the pick"):
        oracle.start_rollout(None)


def test_action_diagnostics_compare_moves_before_either_opens():
    expert = np.zeros((6, 7))
    expert[:4, 6] = 1
    actions = np.zeros((3, 7))
    actions[:, 0] = 0.01  # 1 cm off in x at each step
    actions[:2, 6] = 1
    d = action_diagnostics(actions, expert)
    assert d["open_step"] == 2 and d["expert_open_step"] == 4
    assert d["move_error_cm"] == pytest.approx(1.0)
    rows = [{"success": s, "timed_out": False, "steps": 3, **d} for s in (True, False)]
    metrics = summary(rows, pick_failures=1)
    assert metrics["success_rate"] == 0.5 and metrics["mean_open_delay"] == -2
    assert metrics["success_ci_low"] == pytest.approx(0.0126, abs=1e-4)


def test_step_means_average_each_step_over_the_episodes_that_reach_it():
    a = np.ones((3, 7), np.float32)
    b = 3 * np.ones((2, 7), np.float32)
    means = step_means([a, b], 5)
    np.testing.assert_allclose(means[:2], 2.0)
    np.testing.assert_allclose(means[2], 1.0)
    np.testing.assert_allclose(means[3:], 0.0)
    baseline = MeanTrajectory(max_length=5)
    baseline.means.copy_(torch.from_numpy(means))
    baseline.start_rollout()
    played = [baseline.act(torch.zeros(12, 8, 8))[0].item() for _ in range(7)]
    assert played == [2, 2, 1, 0, 0, 0, 0]
    baseline.start_rollout()
    assert baseline.act(torch.zeros(12, 8, 8))[0].item() == 2


def _robossl(tmp_path, experiment, *overrides):
    env = {**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache"), "MUJOCO_GL": "egl"}
    return subprocess.run(
        [sys.executable, "-m", "robossl.cli", f"experiment={experiment}", *overrides],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )


@pytest.mark.slow
def test_two_demos_replay_open_loop_and_a_policy_trained_on_them_replays_them(tmp_path):
    """Issue 20 section 2a and 2c through the CLI: ``experiment=pvp/learning_check``."""
    run = tmp_path / "check"
    done = _robossl(tmp_path, "pvp/learning_check", f"hydra.run.dir={run}")
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = json.loads((run / "metrics.json").read_text())
    replay = {k.split("/", 2)[2]: v for k, v in metrics.items() if "/pvp.replay/" in k}
    assert replay["placed"] == 2 and replay["max_start_pixel_diff"] < 1
    assert metrics["eval/pvp.placing/rollouts"] == 2
    table = (run / "pvp.placing" / "placing.md").read_text()
    assert metrics["eval/pvp.placing/successes"] == 2, table


@pytest.mark.slow
def test_the_no_vision_baseline_and_the_oracle_run_through_the_placing_evaluator(tmp_path):
    """The baseline without vision, then the reversal oracle, through the same evaluator on
    two demos' starts (a test of its own so the suite's workers run it beside the learning
    check). Neither decides the policy's Table 5.1 claim: that needs model.name=pvp.bc."""
    tiny = [
        "dataset.num_demos=2",
        "dataset.noise=false",
        "dataset.valid_fraction=0.0",
        "dataset.num_workers=0",
        "+trainer.limit_val_batches=0",
        "monitor=null",
        "evaluators.pvp.placing.num_rollouts=2",
        "evaluators.pvp.placing.starts=train",
    ]
    runs = {"baseline": [], "oracle": ["model=pvp_reversal_oracle", "fit=false"]}
    for name, extra in runs.items():
        run = tmp_path / name
        done = _robossl(tmp_path, "pvp/placing_cpu_baseline", *tiny, *extra, f"hydra.run.dir={run}")
        assert done.returncode == 0, done.stderr[-3000:]
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["eval/pvp.placing/rollouts"] == 2 and "eval/pvp.placing/timed_out" in metrics
        assert "pvp.table5_1_policy_places" not in (run / "results.md").read_text()
    # the oracle plays each start's own expert actions exactly
    assert metrics["eval/pvp.placing/mean_move_error_cm"] == pytest.approx(0.0, abs=1e-4)
