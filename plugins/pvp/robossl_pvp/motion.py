"""Collision-free transfer motions: RRTConnect in joint space, and the failures of a motion.

Section 5.3.1 moves the arm between the viewing pose and the pregrasp pose; here that is a
joint-space path planned with OMPL (RRTConnect, shortcut-simplified, interpolated densely
enough for the impedance controller to track), whose goal configuration comes from the robot
library (:func:`robossl_robots.reach.reachable_configuration`: IK of the DH Panda through its
calibration against the simulator, within the limits, collision-free, nearest the arm).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from robossl.errors import ConfigError

__all__ = ["IKFailed", "JointPlanner", "MotionFailure", "PlanningFailed"]


class MotionFailure(ConfigError):
    """A pose the arm cannot reach or a motion that cannot be planned; ``cause`` names it."""

    cause = "motion_failed"


class IKFailed(MotionFailure):
    """No collision-free joint configuration reaches the target pose."""

    cause = "ik_failed"


class PlanningFailed(MotionFailure):
    """RRTConnect found no collision-free path in its time budget."""

    cause = "planning_failed"


class JointPlanner:
    """RRTConnect in the arm's joint space with a plain Python validity function.

    Args:
        lower, upper: joint limits ``(7,)``.
        in_collision: ``q -> bool``; the planner's only view of the scene.
        time_limit: seconds RRTConnect may search.
        resolution: collision-checking step as a fraction of the space's extent (for the
            Panda's 7-D box, 0.005 is 0.06 rad); the returned waypoints are that far apart
            at most, close enough for the impedance controller to track.
    """

    def __init__(
        self,
        lower: Sequence[float],
        upper: Sequence[float],
        in_collision: Callable[[np.ndarray], bool],
        time_limit: float = 2.0,
        resolution: float = 0.005,
    ):
        from ompl import base as ob
        from ompl import util as ou

        ou.setLogLevel(ou.LOG_WARN)
        self.dof = len(lower)
        self.space = ob.RealVectorStateSpace(self.dof)
        bounds = ob.RealVectorBounds(self.dof)
        for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        self.space.setBounds(bounds)
        self.in_collision = in_collision
        self.time_limit, self.resolution = time_limit, resolution

    def plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """``(K, 7)`` waypoints from ``start`` to ``goal`` (both included), collision-free.

        Raises:
            PlanningFailed: no exact solution within the time limit, or an invalid end.
        """
        from ompl import geometric as og

        for name, q in (("start", start), ("goal", goal)):
            if self.in_collision(np.asarray(q, float)):
                raise PlanningFailed(f"the {name} configuration of the transfer is in collision")
        setup = og.SimpleSetup(self.space)
        setup.setStateValidityChecker(self._valid)
        setup.getSpaceInformation().setStateValidityCheckingResolution(self.resolution)
        setup.setStartAndGoalStates(self._state(start), self._state(goal))
        setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
        status = setup.solve(self.time_limit)
        if not setup.haveExactSolutionPath():
            raise PlanningFailed(f"RRTConnect found no path in {self.time_limit} s ({status})")
        setup.simplifySolution()
        path = setup.getSolutionPath()
        path.interpolate()  # states at the validity-checking resolution
        states = [path.getState(i) for i in range(path.getStateCount())]
        return np.array([[s[j] for j in range(self.dof)] for s in states])

    def _valid(self, state) -> bool:
        return not self.in_collision(np.array([state[j] for j in range(self.dof)]))

    def _state(self, q: np.ndarray):
        state = self.space.allocState()
        for j in range(self.dof):
            state[j] = float(q[j])
        return state
