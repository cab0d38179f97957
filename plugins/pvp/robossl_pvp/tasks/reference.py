"""The impedance controller's moving reference: servo moves and 5 Hz relative actions.

Both ways the arm moves go through one reference: it moves from a start pose to a goal
with a minimum-jerk profile over a duration, and the controller tracks it at every physics
step. :meth:`ReferenceTracker.servo` runs such a move to completion (collection's scripted
phases); an action (README's 7 floats) sets one for the next 0.2 s control step.

Consecutive actions chain on the previous step's commanded pose, not on the measured one:
the arm lags its reference by ~1/sqrt(Kp) (30 ms), and restarting from the measured pose
would lose that lag at every step (a quarter of each 2 cm step, measured), so a reversed
demonstration would not retrace its path. When the measured pose is more than the chain
limit from the commanded one (the arm is blocked), the next action starts from the
measured pose instead.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robossl_pvp.control import STIFF, Stiffness, interpolate_pose, min_jerk, pose_error

__all__ = ["ReferenceTracker", "action_delta"]


def action_delta(action: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    """The ``(4, 4)`` relative move of an action, translation and rotation clipped to
    ``bounds`` (metres per axis, radians per component)."""
    t, r = bounds
    delta = np.eye(4)
    delta[:3, 3] = np.clip(action[:3], -t, t)
    rotvec = np.clip(action[3:6], -r, r)
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(
        quat, rotvec / max(np.linalg.norm(rotvec), 1e-12), np.linalg.norm(rotvec)
    )
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat)
    delta[:3, :3] = mat.reshape(3, 3)
    return delta


class ReferenceTracker:
    """The reference pose the impedance controller tracks, and how it moves.

    Args:
        controller: the :class:`~robossl_pvp.control.ImpedanceController` (pose and torques).
        panda: the arm entity (gripper commands).
    """

    def __init__(self, controller, panda):
        self.controller, self.panda = controller, panda
        self.reference = (np.eye(4), np.eye(4), 0.0, 1.0)
        self.chain = False

    def set(self, physics, goal: np.ndarray, duration: float) -> None:
        """Move the reference from the measured pose to ``goal`` over ``duration`` s."""
        start = self.controller.site_pose(physics)
        self.reference = (start, goal, physics.data.time, max(duration, 1e-9))

    def track(self, physics, stiffness: Stiffness) -> None:
        """One controller update towards where the reference is now."""
        start, goal, t0, duration = self.reference
        s = min_jerk((physics.data.time - t0) / duration)
        self.controller.apply(physics, interpolate_pose(start, goal, s), stiffness)

    def action_base(self, physics, chain_limit: tuple[float, float]) -> np.ndarray:
        """The pose an action is relative to: the last commanded one, unless the arm lags it."""
        measured, commanded = self.controller.site_pose(physics), self.reference[1]
        gap = pose_error(commanded, measured)
        close = np.linalg.norm(gap[:3]) <= chain_limit[0]
        close = close and np.linalg.norm(gap[3:]) <= chain_limit[1]
        return commanded if self.chain and close else measured

    def servo(
        self,
        physics,
        target_pose: np.ndarray,
        gripper: float,
        stiffness: Stiffness | None = None,
        duration: float = 1.0,
        record_hz: float | None = None,
        hold: float = 0.0,
    ) -> list[tuple[float, np.ndarray]]:
        """Drive the grip site to ``target_pose``; see :meth:`PvpTask.servo`."""
        self.panda.command_gripper(physics, gripper)
        self.set(physics, target_pose, duration)
        self.chain = False
        stiffness = stiffness or STIFF
        dt = physics.model.opt.timestep
        steps = int(round((duration + hold) / dt))
        period = np.inf if record_hz is None else 1.0 / record_hz
        samples, next_sample = [], 0.0 if record_hz else np.inf
        start = physics.data.time
        for step in range(steps + 1):
            t = physics.data.time - start
            if t >= next_sample - 1e-9:
                samples.append((t, self.controller.site_pose(physics)))
                next_sample += period
            if step == steps:
                break
            self.track(physics, stiffness)
            physics.step()
        return samples
