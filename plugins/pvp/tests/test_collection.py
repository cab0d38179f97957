"""The PvP cycle: eqs 5.2-5.5 exactly, the noise of eqs 5.6-5.7, and real episodes."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robossl_pvp.noise import NoiseConfig, command_to_pose, perturb, place_commands
from robossl_pvp.reversal import place_actions, relative_actions, resample_nearest


def pose(t, rotvec=(0, 0, 0)):
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    out[:3, 3] = t
    return out


def test_resample_takes_the_nearest_pose_in_time():
    """Eq 5.2 on a 120 Hz trajectory of 0.95 s: M̄ = ceil(0.95 / 0.2) = 5, six samples."""
    times = np.arange(115) / 120.0  # t_M = 114/120 = 0.95
    poses = [pose([t, 0, 0]) for t in times]
    out = resample_nearest(times, poses, 0.2)
    assert len(out) == 6
    expected = [0, 24, 48, 72, 96, 114]  # 0.2 s is sample 24; 1.0 s is nearest to the last
    assert [round(p[0, 3] * 120) for p in out] == expected
    # irregular times: nearest, the earlier one on a tie
    times = [0.0, 0.05, 0.15, 0.3, 0.41]  # M̄ = ceil(2.05) = 3; 0.6 s is past the end
    out = resample_nearest(times, [pose([t, 0, 0]) for t in times], 0.2)
    assert [p[0, 3] for p in out] == [0.0, 0.15, 0.41, 0.41]
    times = [0.0, 0.125, 0.375, 0.5]  # 0.25 s lies halfway between two samples
    out = resample_nearest(times, [pose([t, 0, 0]) for t in times], 0.25)
    assert [p[0, 3] for p in out] == [0.0, 0.125, 0.5]
    assert len(resample_nearest([0.0], [pose([1, 2, 3])], 0.2)) == 1


def test_actions_are_relative_moves_along_the_reversed_trajectory():
    """Eqs 5.3-5.5: composing the actions from the clearance pose ends at the grasp pose."""
    rng = np.random.default_rng(0)
    retrieval = [pose(rng.normal(size=3), rng.normal(size=3)) for _ in range(6)]
    place = retrieval[::-1]
    moves = relative_actions(place)
    assert moves.shape == (5, 6)
    for i, move in enumerate(moves):  # ΔT_i = T̄_{M̄-i}^-1 T̄_{M̄-i-1}
        expected = np.linalg.inv(retrieval[5 - i]) @ retrieval[4 - i]
        np.testing.assert_allclose(command_to_pose(move), expected, atol=1e-12)
    reached = place[0]
    for move in moves:
        reached = reached @ command_to_pose(move)
    np.testing.assert_allclose(reached, retrieval[0], atol=1e-12)
    actions = place_actions(moves, num_open=5)
    assert actions.shape == (10, 7) and actions.dtype == np.float32
    np.testing.assert_array_equal(actions[:5, 6], 1)
    np.testing.assert_array_equal(actions[5:], 0)


def test_translation_is_in_the_end_effector_frame():
    start = pose([0, 0, 1], [0, 0, math.pi / 2])  # x of the end effector is world y
    move = relative_actions([start, pose([0, 0.1, 1], [0, 0, math.pi / 2])])[0]
    np.testing.assert_allclose(move, [0.1, 0, 0, 0, 0, 0], atol=1e-12)


def test_perturbation_follows_eqs_5_6_and_5_7():
    config = NoiseConfig()
    command = np.array([0.01, 0.0, -0.02, 0.0, 0.0, math.radians(3)])
    rng = np.random.default_rng(1)
    draws = np.array([perturb(command, rng, config) for _ in range(4000)])
    np.testing.assert_allclose(draws[:, :3].mean(0), command[:3], atol=4e-4)
    np.testing.assert_allclose(draws[:, :3].std(0), 0.005, rtol=0.05)
    # the same draws by hand: (θ + δθ)(e + δe)
    rng = np.random.default_rng(7)
    dt, de = rng.normal(0, 0.005, 3), rng.normal(0, 0.5, 3)
    dtheta = rng.normal(0, config.sigma_theta)
    out = perturb(command, np.random.default_rng(7), config)
    np.testing.assert_allclose(out[:3], command[:3] + dt)
    np.testing.assert_allclose(out[3:], (math.radians(3) + dtheta) * (np.array([0, 0, 1]) + de))


def test_noisy_rollout_records_corrections_back_to_the_expert():
    rng = np.random.default_rng(3)
    retrieval = [pose(0.05 * rng.normal(size=3), 0.05 * rng.normal(size=3)) for _ in range(9)]
    place = retrieval[::-1]
    executed, recorded = place_commands(place)
    np.testing.assert_allclose(executed, relative_actions(place), atol=1e-12)
    np.testing.assert_array_equal(executed, recorded)
    config = NoiseConfig()
    executed, recorded = place_commands(place, np.random.default_rng(0), config)
    noisy = config.noisy_steps(8)
    assert noisy == 6
    assert not np.allclose(executed[:noisy], recorded[:noisy])
    np.testing.assert_array_equal(executed[noisy:], recorded[noisy:])
    commanded = place[0]
    for i in range(8):  # each recorded action leads from the commanded pose to the expert's
        reached = commanded @ command_to_pose(recorded[i])
        np.testing.assert_allclose(reached, place[i + 1], atol=1e-9)
        commanded = commanded @ command_to_pose(executed[i])
    np.testing.assert_allclose(commanded, place[-1], atol=1e-9)


@pytest.mark.parametrize("steps", [0, 1])
def test_short_trajectories(steps):
    place = [pose([0, 0, i]) for i in range(steps + 1)]
    assert relative_actions(place).shape == (steps, 6)
    assert place_actions(relative_actions(place)).shape == (steps + 5, 7)


# -- the real simulator -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def collector():
    from robossl_pvp.collection import CollectionConfig, Collector
    from robossl_pvp.tasks import make_dish_rack

    env = make_dish_rack(num_plates=2, image_size=64, random_state=0)
    env.reset()
    return Collector(env, CollectionConfig())


def test_ik_reaches_grip_site_poses_in_mujoco(collector):
    """The calibration is constant and IK solutions land on the grip-site target to ~1 mm."""
    import torch

    calibration = collector.calibration()
    assert calibration.residual_m < 1e-5
    task, physics = collector.task, collector.env.physics
    before = task.arm_qpos(physics)
    q_ref = collector.robot.sample(3, torch.Generator().manual_seed(4)).numpy()
    for q in q_ref:
        target = collector._grip_pose_at(q)
        solution = collector._configuration(calibration, target, q, lambda q: False)
        reached = collector._grip_pose_at(solution)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1.5e-3
        assert np.linalg.norm(reached[:3, :3] - target[:3, :3]) < 2e-2
    np.testing.assert_array_equal(task.arm_qpos(physics), before)  # the state is restored


def test_unreachable_or_colliding_grip_poses_fail_the_episode_as_ik_failed(collector):
    from robossl.errors import ConfigError
    from robossl_pvp.motion import IKFailed

    calibration = collector.calibration()
    far = np.eye(4)
    far[:3, 3] = [2.5, 0.0, 1.0]
    with pytest.raises(IKFailed, match="no collision-free IK solution") as err:
        collector._configuration(calibration, far, np.zeros(7), lambda q: False)
    assert err.value.cause == "ik_failed" and isinstance(err.value, ConfigError)
    q = collector.task.arm_qpos(collector.env.physics)
    reachable = collector._grip_pose_at(q)
    with pytest.raises(IKFailed, match="within tolerance, all in collision"):
        collector._configuration(calibration, reachable, q, lambda q: True)


@pytest.mark.slow
def test_one_real_episode(collector):
    """A full cycle at 64x64: a demonstration of eq 5.5's shape, or a cause from the list."""
    from robossl_pvp.collection import CAUSES

    results = [collector.collect_episode(seed) for seed in (0, 4)]
    for result in results:
        assert result.cause is None or result.cause in CAUSES, result.detail
        assert result.timings["grasp_planning"] < 2.0
    done = [r for r in results if r.cause is None]
    assert done, [(r.cause, r.detail) for r in results]
    result = done[0]
    steps = result.attrs["num_place_steps"]
    assert steps >= 5  # 2 x 1.2 s of retrieval at 5 Hz
    assert result.actions.shape == (steps + 5, 7)
    assert result.obs["wrist_rgb"].shape == (steps + 5, 64, 64, 3)
    assert result.obs["wrist_rgb"].dtype == np.uint8
    np.testing.assert_array_equal(result.actions[:steps, 6], 1)
    np.testing.assert_array_equal(result.actions[steps:], 0)
    assert result.tactile and result.tactile[-1].coverage >= collector.config.min_coverage
    # the place moves end where the retrieval started: the grasp pose, below the clearance
    assert result.actions[:steps, 2].sum() > 0.1  # net motion along the approach axis


# -- the robot's own verdicts and the uninterrupted cycle -------------------------------------
def _reading(forces=(5.0, 5.0), centroids=((0.0, 0.0), (0.0, 0.0))):
    from robossl_pvp.tactile import TactileReading

    images = np.zeros((2, 4, 4), np.float32)
    return TactileReading(images, np.full(2, 1e-4), np.array(forces), np.array(centroids), 2.56e-4)


def _seen(name, top):
    from robossl_pvp.perception import Detection

    points = np.asarray(top, float) + np.zeros((40, 3))
    return {name: Detection(name, "plate", name.split()[0], points, 40, name)}


def test_onboard_verdict_keeps_a_clean_place_and_names_each_reason_to_discard(collector):
    from robossl_pvp.grasping import Grasp

    grasp = Grasp(np.eye(4), 0.012, 1.0, "blue plate", 0.01)
    at = np.eye(4)
    before = _seen("blue plate", [0.0, 0.1, 0.2])
    verdict = collector.onboard_verdict
    assert verdict(at, _reading(), (_reading(), at), before, before, grasp) == ""
    assert "lost contact" in verdict(
        at, _reading(), (_reading(forces=(0.0, 4.0)), at), before, before, grasp
    )
    short = pose([0, 0, 0.02])  # the arm stopped 2 cm before the grasp pose
    assert "2.0 cm" in verdict(at, _reading(), (_reading(), short), before, before, grasp)
    slid = _reading(centroids=((0.0, 0.01), (0.0, 0.01)))  # 1 cm along the pads
    assert "10.0 mm on the pads" in verdict(at, _reading(), (slid, at), before, before, grasp)
    moved = _seen("blue plate", [0.0, 0.13, 0.2])
    assert "3.0 cm from where it was" in verdict(
        at, _reading(), (_reading(), at), before, moved, grasp
    )
    assert "does not see" in verdict(at, _reading(), (_reading(), at), before, {}, grasp)


def test_interventions_come_from_the_robots_signals_and_a_person_puts_things_back():
    """Off the table, out of its place, held by a closed gripper: each is what the robot's
    camera, pads and gripper width report; put_back restores the scene and the check passes."""
    from robossl_pvp.collection import CollectionConfig, Collector
    from robossl_pvp.cycle import _check
    from robossl_pvp.tasks import make_dish_rack

    env = make_dish_rack(num_plates=2, image_size=64, random_state=3)
    env.reset()
    collector = Collector(env, CollectionConfig(planner="point_cloud"))
    task, physics = env.task, env.physics
    places = {name: d.top for name, d in collector.view().items()}
    assert len(places) == 2
    assert _check(collector, places, 0.06, 0.03) == (None, "")
    first, second = task.plates
    first.set_pose(physics, position=[3.0, 0.0, -0.7])  # off the table, on the floor
    physics.forward()
    assert _check(collector, places, 0.06, 0.03)[0] == "object_lost"
    task.put_back(physics, [first.name])
    assert task.object_in_goal(physics, first.name)
    second.set_pose(physics, position=[0.25, -0.25, 0.02], quaternion=[1, 0, 0, 0])  # on the table
    task.servo(physics, task.ee_pose(physics), gripper=0.0, duration=0.3)
    kind, detail = _check(collector, places, 0.06, 0.03)
    assert kind == "object_out_of_place" and second.name in detail
    task.put_back(physics, [second.name])
    task.servo(physics, task.ee_pose(physics), gripper=1.0, duration=0.5)  # fingers shut
    assert _check(collector, places, 0.06, 0.03)[0] == "stuck_in_gripper"
    task.servo(physics, task.ee_pose(physics), gripper=0.0, duration=0.5)
    assert _check(collector, places, 0.06, 0.03) == (None, "")


@pytest.mark.slow
def test_cycles_chain_on_one_reset_and_score_only_with_the_simulator():
    from robossl_pvp.collection import CAUSES, CollectionConfig, Collector
    from robossl_pvp.cycle import INTERVENTIONS, run_cycles
    from robossl_pvp.tasks import make_dish_rack

    env = make_dish_rack(num_plates=2, image_size=64, random_state=0)
    resets = []
    reset = env.reset
    env.reset = lambda: resets.append(1) or reset()
    collector = Collector(env, CollectionConfig(planner="point_cloud"))
    seen = []
    records = run_cycles(collector, 5, 2, on_result=lambda k, r: seen.append((k, r.cause)))
    assert len(resets) == 1  # one reset for the run, none between its cycles
    assert [r.cycle for r in records] == [0, 1] and [k for k, _ in seen] == [0, 1]
    for r in records:
        assert r.outcome in ("kept", "discarded", "intervention")
        assert r.cause is None or r.cause in CAUSES
        assert (r.intervention is None) == (r.outcome != "intervention")
        assert r.intervention is None or r.intervention in INTERVENTIONS
        assert 0 <= r.sim_misplaced <= 2


@pytest.mark.slow
def test_fig_5_7_through_the_cli_runs_uninterrupted_cycles_per_setting(tmp_path):
    """``robossl ... evaluators=[pvp_collection]``: runs of chained cycles for every setting,
    the same runs (scene seeds) in each, a row per cycle and the paired tests."""
    import csv
    import json
    import os
    import subprocess
    import sys

    run_dir = tmp_path / "run"
    command = [
        sys.executable,
        "-m",
        "robossl.cli",
        "simulator=pvp_dish_rack",
        "simulator.image_size=64",
        "simulator.num_plates=2",
        "evaluators=[pvp_collection]",
        "evaluators.pvp.collection.num_runs=1",
        "evaluators.pvp.collection.cycles_per_run=2",
        "evaluators.pvp.collection.num_workers=0",
        "fit=false",
        f"hydra.run.dir={run_dir}",
    ]
    env = {**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache"), "MUJOCO_GL": "egl"}
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    with open(run_dir / "pvp.collection" / "collection_cycles.csv") as f:
        cycles = list(csv.DictReader(f))
    assert [(c["setting"], c["cycle"]) for c in cycles] == [
        (s, k) for s in ("naive", "tr", "ccg", "ccg_tr") for k in ("0", "1")
    ]
    with open(run_dir / "pvp.collection" / "collection_paired.csv") as f:
        assert len(list(csv.DictReader(f))) == 6  # every pair of the four settings
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for setting in ("naive", "tr", "ccg", "ccg_tr"):
        assert 0 <= metrics[f"eval/pvp.collection/pad_pairs/{setting}/kept"] <= 2
        assert metrics[f"eval/pvp.collection/pad_pairs/{setting}/cycles_per_intervention"] > 0
