"""reachable_configuration: IK, then limits, then collisions, then the nearest to a reference."""

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_robots import robots
from robossl_robots.calibration import calibrate
from robossl_robots.ik import inverse_kinematics
from robossl_robots.reach import reachable_configuration

PANDA = robots.get("panda")


def configurations(n, seed=1):
    return PANDA.sample(n, torch.Generator().manual_seed(seed)).numpy()


@pytest.fixture(scope="module")
def identity():
    return calibrate(lambda q: PANDA.fk(torch.as_tensor(q)).numpy(), PANDA, configurations(4))


def pose_of(q):
    return PANDA.fk(torch.as_tensor(q)).numpy()


def test_the_pose_is_reached_inside_the_limits(identity):
    q_true = configurations(1, seed=3)[0]
    target = pose_of(q_true)
    reach = reachable_configuration(PANDA, identity, target, q_true, lambda q: False)
    assert reach.reached and reach.num_solutions == 16 and reach.num_reaching >= 1
    reached = pose_of(reach.q)
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
    assert np.linalg.norm(reached[:3, :3] - target[:3, :3]) < 1e-2
    assert PANDA.within_limits(torch.as_tensor(reach.q))


def test_the_nearest_collision_free_solution_wins_and_collisions_are_checked_nearest_first(
    identity,
):
    q_true = configurations(1, seed=3)[0]
    free = reachable_configuration(PANDA, identity, pose_of(q_true), q_true, lambda q: False)
    checked = []

    def blocked_near_the_first(q):
        checked.append(q.copy())
        return np.linalg.norm(q - free.q) < 1e-6  # the nearest solution collides

    reach = reachable_configuration(
        PANDA, identity, pose_of(q_true), q_true, blocked_near_the_first
    )
    assert free.num_reaching >= 2  # a redundant arm: many solutions reach the pose
    assert reach.reached and np.linalg.norm(reach.q - free.q) > 1e-6
    distances = [np.linalg.norm(q - q_true) for q in checked]
    assert distances == sorted(distances) and len(checked) >= 2
    np.testing.assert_array_equal(checked[-1], reach.q)  # no check after the first free one


def test_the_same_seed_gives_the_same_configuration(identity):
    q_true = configurations(1, seed=5)[0]
    near = configurations(1, seed=6)[0]
    runs = [
        reachable_configuration(PANDA, identity, pose_of(q_true), near, lambda q: False, seed=s)
        for s in (7, 7)
    ]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)


def test_out_of_reach_gives_none(identity):
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]
    reach = reachable_configuration(PANDA, identity, far, np.zeros(7), lambda q: False)
    assert reach.q is None and not reach.reached and reach.num_reaching == 0


def test_unreached_poses_can_fall_back_to_the_lowest_error_collision_free_solution(identity):
    """Tolerance 0: nothing reaches, so the fallback orders by pose error, not by distance."""
    target = pose_of(configurations(1, seed=3)[0])
    solutions = inverse_kinematics(
        PANDA, identity.flange_goal(target), 16, generator=torch.Generator().manual_seed(0)
    )
    within = np.flatnonzero(PANDA.within_limits(solutions.q[0]).numpy())
    first, second = solutions.q[0, within[0]].numpy(), solutions.q[0, within[1]].numpy()

    def reach(in_collision):
        return reachable_configuration(
            PANDA,
            identity,
            target,
            np.zeros(7),
            in_collision,
            pos_tol=0.0,
            closest_if_unreached=True,
        )

    best = reach(lambda q: False)
    assert not best.reached and best.num_reaching == 0
    np.testing.assert_array_equal(best.q, first)
    np.testing.assert_array_equal(reach(lambda q: bool(np.all(q == first))).q, second)


def test_everything_in_collision_gives_none(identity):
    target = pose_of(configurations(1, seed=3)[0])
    for closest in (False, True):
        reach = reachable_configuration(
            PANDA, identity, target, np.zeros(7), lambda q: True, closest_if_unreached=closest
        )
        assert reach.q is None and not reach.reached and reach.num_reaching >= 1


def test_a_bad_pose_is_a_config_error(identity):
    with pytest.raises(ConfigError, match="rigid transforms"):
        reachable_configuration(PANDA, identity, 2 * np.eye(4), np.zeros(7), lambda q: False)
