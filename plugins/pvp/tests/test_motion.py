"""Transfer motions: the GGIK calibration, IK through robossl_ggik.solve, RRTConnect paths."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from robossl.errors import ConfigError
from robossl_ggik import robots
from robossl_pvp.motion import IKFailed, JointPlanner, PlanningFailed, calibrate, solve_ik

PANDA = robots.get("panda")


def random_pose(rng, scale=0.3):
    out = np.eye(4)
    out[:3, :3] = Rotation.random(random_state=rng.integers(1000)).as_matrix()
    out[:3, 3] = scale * rng.normal(size=3)
    return out


def configurations(n, seed=1):
    return PANDA.sample(n, torch.Generator().manual_seed(seed)).numpy()


def test_calibration_recovers_base_and_tool():
    rng = np.random.default_rng(0)
    base, tool = random_pose(rng), random_pose(rng, 0.1)

    def sim(q):
        return base @ PANDA.fk(torch.as_tensor(q)).numpy() @ tool

    calibration = calibrate(sim, PANDA, configurations(5))
    np.testing.assert_allclose(calibration.base, base, atol=1e-9)
    np.testing.assert_allclose(calibration.tool, tool, atol=1e-9)
    assert calibration.residual < 1e-9
    q = configurations(1, seed=9)[0]
    np.testing.assert_allclose(
        calibration.grip_pose(PANDA.fk(torch.as_tensor(q)).numpy()), sim(q), atol=1e-9
    )


def test_calibration_refuses_a_model_with_other_joint_zeros():
    def sim(q):
        return PANDA.fk(torch.as_tensor(q + np.array([0, 0, 0, 0.05, 0, 0, 0]))).numpy()

    with pytest.raises(ConfigError, match="does not match GGIK's DH Panda"):
        calibrate(sim, PANDA, configurations(5))


def identity_calibration():
    return calibrate(lambda q: PANDA.fk(torch.as_tensor(q)).numpy(), PANDA, configurations(4))


def test_ik_reaches_the_pose_near_the_reference():
    calibration = identity_calibration()
    q_true = configurations(1, seed=3)[0]
    target = calibration.grip_pose(PANDA.fk(torch.as_tensor(q_true)).numpy())
    q = solve_ik(PANDA, calibration, target, q_true, lambda q: False)
    reached = calibration.grip_pose(PANDA.fk(torch.as_tensor(q)).numpy())
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
    assert np.linalg.norm(reached[:3, :3] - target[:3, :3]) < 1e-2
    assert PANDA.within_limits(torch.as_tensor(q))


def test_unreachable_or_colliding_targets_fail_as_ik_failed():
    calibration = identity_calibration()
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]
    with pytest.raises(IKFailed, match="no collision-free IK solution") as err:
        solve_ik(PANDA, calibration, far, np.zeros(7), lambda q: False)
    assert err.value.cause == "ik_failed" and isinstance(err.value, ConfigError)
    reachable = PANDA.fk(torch.as_tensor(configurations(1, seed=3)[0])).numpy()
    with pytest.raises(IKFailed):
        solve_ik(PANDA, calibration, reachable, np.zeros(7), lambda q: True)


def wall(q):
    """A wall across the first joint's range, open only where the second joint is high."""
    return abs(q[0]) < 0.3 and q[1] < 1.0


def test_rrtconnect_path_avoids_the_obstacle():
    # RRTConnect stops at its first path (milliseconds here): the limit only guards a hang,
    # so a loaded machine cannot make this fail (it was 2 s of wall-clock time)
    planner = JointPlanner([-2, -2], [2, 2], wall, time_limit=30.0, resolution=0.01)
    start, goal = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    path = planner.plan(start, goal)
    np.testing.assert_allclose(path[0], start)
    np.testing.assert_allclose(path[-1], goal)
    extent = np.hypot(4, 4)
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 0.01 * extent + 1e-9
    assert not any(wall(q) for q in path)  # valid at the checking resolution
    assert path[:, 1].max() >= 1.0  # it went through the opening


def test_planning_failures():
    planner = JointPlanner([-2, -2], [2, 2], lambda q: abs(q[0]) < 0.3, time_limit=0.2)
    with pytest.raises(PlanningFailed, match="no path") as err:
        planner.plan(np.array([-1.0, 0.0]), np.array([1.0, 0.0]))
    assert err.value.cause == "planning_failed"
    with pytest.raises(PlanningFailed, match="goal configuration"):
        planner.plan(np.array([-1.0, 0.0]), np.array([0.0, 0.0]))
