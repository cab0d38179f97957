"""Fig 5.8's kinesthetic baseline: the scripted teacher's geometry and statistics exactly, and
one tiny real run of ``experiment=pvp/data_efficiency`` with ``dataset.source=kinesthetic``."""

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
from robossl_pvp.kinesthetic import KinestheticConfig, kinesthetic_length, kinesthetic_poses


def _pose(rotvec, position) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    pose[:3, 3] = position
    return pose


START = _pose([np.pi, 0.0, 0.0], [-0.05, 0.02, 0.42])
GOAL = _pose([np.pi - 0.3, 0.2, 0.1], [0.25, -0.1, 0.12])


def test_path_ends_exactly_at_the_goal_and_inserts_down_the_approach_axis():
    config = replace(KinestheticConfig(), tremor_sigma=0.0)
    poses = kinesthetic_poses(START, GOAL, 17, np.random.default_rng(3), config)
    assert len(poses) == 18
    np.testing.assert_array_equal(poses[0], START)
    np.testing.assert_array_equal(poses[-1], GOAL)
    # the insertion: the last poses lie on the goal's approach axis, above it, descending
    offsets = np.array([p[:3, 3] - GOAL[:3, 3] for p in poses])
    along = offsets @ GOAL[:3, 2]
    lateral = np.linalg.norm(offsets - along[:, None] * GOAL[:3, 2], axis=1)
    on_axis = np.flatnonzero(lateral < 1e-9)
    assert 4 <= len(on_axis) <= 9  # 25-45 % of 17 steps, plus the via point itself
    assert np.all(np.diff(along[on_axis]) >= 0) and -0.11 <= along[on_axis[0]] <= -0.05
    for pose in poses:  # rotations stay rotations
        np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)


def test_without_variability_the_path_is_the_minimum_jerk_straight_line():
    still = KinestheticConfig(
        transport_share=(0.6, 0.6),
        via_height=(0.08, 0.08),
        bow_sigma=0.0,
        warp_range=(1.0, 1.0),
        wobble_sigma=0.0,
        tremor_sigma=0.0,
    )
    a = kinesthetic_poses(START, GOAL, 10, np.random.default_rng(0), still)
    b = kinesthetic_poses(START, GOAL, 10, np.random.default_rng(1), still)
    np.testing.assert_allclose(np.stack(a), np.stack(b), atol=1e-12)
    via = GOAL[:3, 3] - 0.08 * GOAL[:3, 2]
    s = np.linspace(0, 1, 7)
    expected = START[:3, 3] + (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None] * (via - START[:3, 3])
    np.testing.assert_allclose([p[:3, 3] for p in a[:7]], expected, atol=1e-12)


def test_paths_and_lengths_vary_as_section_5_4_3_measured():
    config, rng = KinestheticConfig(), np.random.default_rng(0)
    lengths = np.array([kinesthetic_length(29.41, rng, config) for _ in range(4000)])
    # 41.66 (5.69) steps against PvP's 29.41: the dissertation's kinesthetic statistics
    assert lengths.mean() == pytest.approx(41.66, abs=0.3)
    assert lengths.std() == pytest.approx(5.69, abs=0.3)
    middles = np.array(
        [kinesthetic_poses(START, GOAL, 20, rng, config)[6][:3, 3] for _ in range(200)]
    )
    assert 0.01 < middles.std(0).max() < 0.05  # centimetres of spread, not metres
    with pytest.raises(ValueError, match="at least 4"):
        kinesthetic_poses(START, GOAL, 3, rng, config)


TINY = [
    "experiment=pvp/data_efficiency",
    "dataset.num_demos=1",
    "dataset.num_workers=0",
    "model.width=8",
    "model.hidden=[16]",
    "trainer.max_epochs=1",
    "evaluators.placing.num_rollouts=1",
    "evaluators.placing.max_steps=4",
]


def test_the_experiment_trains_on_every_demo_and_scores_placing():
    cfg = compose_config("experiment=pvp/data_efficiency")
    assert (cfg.dataset.source, cfg.dataset.valid_fraction) == ("pvp", 0.0)
    assert cfg.trainer.limit_val_batches == 0 and cfg.monitor is None
    assert list(cfg.evaluators) == ["placing"] and cfg.evaluators.placing.num_rollouts == 4
    assert cfg.optimized_metric == "eval/placing/success_rate"
    with pytest.raises(ConfigError, match="dataset.source"):
        check_kwargs(PvPDemos, {"source": "teleoperation"}, "dataset")


@pytest.mark.slow
def test_a_kinesthetic_run_trains_the_policy_and_places_from_the_pvp_picks(tmp_path):
    """One kinesthetic demonstration, scaled from the PvP set of the same settings (both
    cached), trains the BC policy through the runner; pvp.placing scores it."""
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
    assert 0 <= metrics["eval/placing/success_rate"] <= 1 and "train/loss" in metrics
    assert read_checkpoint(out / "checkpoints" / "last.ckpt")["epoch"] == 0
    entries = sorted(cache.glob("pvp-demos-*/demos.hdf5"))
    assert len(entries) == 2  # PvP first, then the teacher
    kinds = {
        DemoFile(p, action_dim=7).env_args.get("source", "pvp"): DemoFile(p, action_dim=7)
        for p in entries
    }
    assert set(kinds) == {"pvp", "kinesthetic"}
    assert kinds["kinesthetic"].num_demos == 1 and kinds["pvp"].num_demos == 1
    # the scripted teacher is slower than the reversed retrieval, as a person was
    assert kinds["kinesthetic"].lengths[0] > kinds["pvp"].lengths[0]
