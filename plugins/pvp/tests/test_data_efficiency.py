"""Fig 5.8's kinesthetic baseline: the scripted teacher's geometry and statistics exactly, and
one tiny real ``pvp.data_efficiency`` run (one demonstration of each kind, one rollout)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from torch.utils.tensorboard import SummaryWriter

from robossl.evaluation import EvalContext
from robossl.sim import SimulatorSpec
from robossl_pvp.demos import DemoFile
from robossl_pvp.evaluators.data_efficiency import DataEfficiency
from robossl_pvp.kinesthetic import KinestheticConfig, kinesthetic_length, kinesthetic_poses
from robossl_pvp.tasks import make_dish_rack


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


@pytest.mark.slow
def test_tiny_run_collects_both_kinds_trains_and_places_from_the_same_picks(tmp_path):
    out = tmp_path / "data_efficiency"
    out.mkdir()
    writer = SummaryWriter(str(tmp_path / "tb"))
    simulator = SimulatorSpec.of(make_dish_rack, image_size=64)
    ctx = EvalContext(None, None, None, simulator, None, out, writer, 0, "data_efficiency")
    evaluator = DataEfficiency(
        sizes=[1], num_rollouts=1, max_steps=4, epochs=1, width=8, hidden=[16]
    )
    metrics = evaluator(ctx)
    assert set(metrics) == {
        f"{s}/{m}"
        for s in ("pvp", "kinesthetic")
        for m in ("mean_length", "std_length", "1/success_rate")
    }
    for source in ("pvp", "kinesthetic"):
        demos = DemoFile(out / f"{source}_demos.hdf5", action_dim=7)
        assert demos.num_demos == 1 and demos.env_args["source"] == source
        assert metrics[f"{source}/mean_length"] == demos.lengths[0]
    # the scripted teacher is slower than the reversed retrieval, as a person was
    assert metrics["kinesthetic/mean_length"] > metrics["pvp/mean_length"]
    rows = (out / "data_efficiency.csv").read_text().splitlines()
    assert len(rows) == 3
    pick_failures = {row.split(",")[5] for row in rows[1:]}
    assert len(pick_failures) == 1  # both models started from the same picks
    assert (out / "data_efficiency.png").is_file()
    writer.close()
    events = EventAccumulator(str(tmp_path / "tb"))
    events.Reload()
    assert not events.Tags()["scalars"]  # the core logs the metrics, not the evaluator
