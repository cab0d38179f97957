"""Fig 5.8's baseline, the scripted variable-path teacher: its geometry, pace and gripper
timing exactly, and one tiny real run of ``experiment=pvp/data_efficiency`` with
``dataset.source=kinesthetic``."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robossl.checkpoints import read_checkpoint
from robossl.errors import ConfigError
from robossl.runner import run
from robossl.testing import compose_config
from robossl.validation import check_kwargs
from robossl_pvp.dataset import PvPDemos
from robossl_pvp.demos import DemoFile
from robossl_pvp.kinesthetic import (
    KinestheticConfig,
    kinesthetic_actions,
    kinesthetic_poses,
    segment_steps,
)


def _pose(rotvec, position) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    pose[:3, 3] = position
    return pose


START = _pose([np.pi, 0.0, 0.0], [-0.05, 0.02, 0.42])
GOAL = _pose([np.pi - 0.3, 0.2, 0.1], [0.25, -0.1, 0.12])


def test_path_ends_exactly_at_the_goal_and_inserts_down_the_approach_axis():
    config = replace(KinestheticConfig(), tremor_sigma=0.0)
    poses = kinesthetic_poses(START, GOAL, np.random.default_rng(3), config)
    np.testing.assert_array_equal(poses[0], START)
    np.testing.assert_array_equal(poses[-1], GOAL)
    # the insertion: the last poses lie on the goal's approach axis, above it, descending
    offsets = np.array([p[:3, 3] - GOAL[:3, 3] for p in poses])
    along = offsets @ GOAL[:3, 2]
    lateral = np.linalg.norm(offsets - along[:, None] * GOAL[:3, 2], axis=1)
    on_axis = np.flatnonzero(lateral < 1e-9)
    assert len(on_axis) >= 3 and on_axis[-1] == len(poses) - 1
    assert np.all(np.diff(along[on_axis]) >= 0) and -0.11 <= along[on_axis[0]] <= -0.05
    for pose in poses:  # rotations stay rotations
        np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)


STILL = KinestheticConfig(
    hand_speed=(0.1, 0.1),
    insertion_speed=(0.03, 0.03),
    via_height=(0.08, 0.08),
    bow_sigma=0.0,
    warp_range=(1.0, 1.0),
    wobble_sigma=0.0,
    tremor_sigma=0.0,
)


def test_without_variability_the_path_is_the_minimum_jerk_straight_line_at_the_set_pace():
    a = kinesthetic_poses(START, GOAL, np.random.default_rng(0), STILL)
    b = kinesthetic_poses(START, GOAL, np.random.default_rng(1), STILL)
    np.testing.assert_allclose(np.stack(a), np.stack(b), atol=1e-12)
    via = GOAL[:3, 3] - 0.08 * GOAL[:3, 2]
    transport = segment_steps(float(np.linalg.norm(via - START[:3, 3])), 0.1)
    insertion = segment_steps(0.08, 0.03)  # 8 cm at 3 cm/s: 2.67 s, 14 steps
    assert insertion == 14 and len(a) == transport + insertion + 1
    s = np.linspace(0, 1, transport + 1)
    expected = START[:3, 3] + (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None] * (via - START[:3, 3])
    np.testing.assert_allclose([p[:3, 3] for p in a[: transport + 1]], expected, atol=1e-12)


def test_lengths_follow_the_path_and_the_drawn_pace_not_a_target_statistic():
    config, rng = KinestheticConfig(), np.random.default_rng(0)
    near = START.copy()
    near[:3, 3] = GOAL[:3, 3] - 0.2 * GOAL[:3, 2]
    far_lengths = [len(kinesthetic_poses(START, GOAL, rng, config)) for _ in range(200)]
    near_lengths = [len(kinesthetic_poses(near, GOAL, rng, config)) for _ in range(200)]
    assert np.mean(far_lengths) > np.mean(near_lengths) + 3
    assert np.std(far_lengths) > 1  # the pace varies from demonstration to demonstration
    middles = np.array([kinesthetic_poses(START, GOAL, rng, config)[6][:3, 3] for _ in range(200)])
    assert 0.01 < middles.std(0).max() < 0.05  # centimetres of spread, not metres


def test_the_teachers_gripper_timing_is_its_own_and_ends_with_the_release():
    config = replace(STILL, pause_steps=(2, 2), dwell_steps=(1, 3), extra_open_steps=(0, 2))
    poses = kinesthetic_poses(START, GOAL, np.random.default_rng(0), config)
    seen = set()
    for k in range(40):
        actions = kinesthetic_actions(poses, np.random.default_rng(k), config, num_open=5)
        moves = len(poses) - 1
        np.testing.assert_array_equal(actions[:2, :6], 0)  # the idle pause, gripper closed
        closed = int((actions[:, 6] == 1).sum())
        assert (actions[:closed, 6] == 1).all() and (actions[closed:, 6] == 0).all()
        assert 2 + moves + 1 <= closed <= 2 + moves + 3  # pause + moves + dwell
        assert 5 <= len(actions) - closed <= 7
        np.testing.assert_array_equal(actions[closed:, :6], 0)
        seen.add((closed, len(actions)))
    assert len(seen) > 3


TINY = [
    "experiment=pvp/data_efficiency",
    "dataset.num_demos=1",
    "dataset.num_workers=0",
    "model.width=8",
    "model.hidden=[16]",
    "trainer.max_epochs=1",
    "evaluators.pvp.placing.num_rollouts=1",
    "evaluators.pvp.placing.max_steps=4",
]


def test_the_experiment_trains_on_every_demo_and_scores_placing():
    cfg = compose_config("experiment=pvp/data_efficiency")
    assert (cfg.dataset.source, cfg.dataset.valid_fraction) == ("pvp", 0.0)
    assert cfg.trainer.limit_val_batches == 0 and cfg.monitor is None
    assert list(cfg.evaluators.pvp) == ["placing"] and cfg.evaluators.pvp.placing.num_rollouts == 8
    assert cfg.optimized_metric == "eval/pvp.placing/success_rate"
    with pytest.raises(ConfigError, match="dataset.source"):
        check_kwargs(PvPDemos, {"source": "teleoperation"}, "dataset")


@pytest.mark.slow
def test_a_kinesthetic_run_trains_the_policy_and_places_from_the_pvp_picks(tmp_path):
    """One demonstration of the scripted teacher trains the BC policy through the runner;
    pvp.placing scores it from the PvP picks."""
    out, cache = tmp_path / "run", tmp_path / "cache"
    cfg = compose_config(
        *TINY,
        "dataset.source=kinesthetic",
        "seed=2",  # the teacher places its first episode (seed 0 misplaces its first four)
        f"paths.output_dir={out}",
        f"paths.cache_dir={cache}",
    )
    run(cfg)
    metrics = json.loads((out / "metrics.json").read_text())
    assert 0 <= metrics["eval/pvp.placing/success_rate"] <= 1 and "train/loss" in metrics
    assert read_checkpoint(out / "checkpoints" / "last.ckpt")["epoch"] == 0
    entries = sorted(cache.glob("pvp-demos-*/demos.hdf5"))
    assert len(entries) == 1  # the teacher no longer reads a PvP set for its lengths
    demos = DemoFile(entries[0], action_dim=7)
    assert demos.env_args["source"] == "kinesthetic" and demos.num_demos == 1
