"""Transfer motions: RRTConnect paths in joint space and their failures."""

import numpy as np
import pytest

from robossl_pvp.motion import JointPlanner, PlanningFailed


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
