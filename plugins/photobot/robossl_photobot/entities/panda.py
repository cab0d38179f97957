"""The Franka Panda holding an RGB-D camera, and its calibration against the DH Panda.

The arm is the robot library's :class:`~robossl_robots.panda.PandaArm` (robosuite's Panda MJCF
with its meshes). Instead of the gripper, a RealSense-sized camera housing (90 x 25 x 25 mm)
sits on the flange with the MuJoCo camera at its front face, looking along the flange's
approach axis. Its actuators are removed: the camera is positioned kinematically (joint angles
set and the kinematics recomputed), which is all a camera needs and keeps every view exactly
at the IK solution.

IK is solved for the DH Panda (:mod:`robossl_robots.robots`), whose poses are the flange in
link 0's frame. ``T_world_camera(q) = base @ FK(q) @ tool`` with two constant transforms;
:meth:`PandaCamera.measure_calibration` measures them from MuJoCo with the robot library's
:func:`~robossl_robots.calibration.calibrate` (they would not explain other configurations if
robosuite's joint zeros or link offsets differed from the DH table).
"""

from __future__ import annotations

import numpy as np

from robossl_photobot.camera import opencv_from_mujoco
from robossl_photobot.entities.base import SCENE_BIT
from robossl_robots.calibration import Calibration, calibrate
from robossl_robots.panda import PandaArm
from robossl_robots.robots import Robot

__all__ = ["HOME_QPOS", "PandaCamera"]

#: The start of every episode: the camera at about (0.4, 0, 1.1) m looking at the scene's
#: centre (an IK solution of ``look_at`` rounded to 1e-4 rad; the studio's initial view).
HOME_QPOS = np.array([0.0599, -0.6457, 0.0009, -2.8647, 0.1908, 3.4456, 2.1957])


class PandaCamera(PandaArm):
    """robosuite's Panda on a pedestal with an RGB-D camera on its flange.

    Args:
        fovy: the camera's vertical field of view, degrees (58: a RealSense D435's depth
            stream; the intrinsics follow from it and the image size).
        pedestal_height: height of the arm's base above the floor, metres.

    Attributes:
        camera: the MJCF camera element.
        joints, base_body, flange_body: see :class:`~robossl_robots.panda.PandaArm`.
    """

    def _build(self, fovy: float = 58.0, pedestal_height: float = 0.6):
        super()._build()
        root = self._mjcf_root
        for actuator in list(root.actuator.all_children()):
            actuator.remove()
        for geom in root.find_all("geom"):
            if geom.contype is None and geom.conaffinity is None:  # the collision meshes
                geom.contype, geom.conaffinity = SCENE_BIT, 0
        root.worldbody.add(
            "geom",
            name="pedestal",
            type="box",
            size=[0.2, 0.2, pedestal_height / 2],
            pos=[-0.05, 0, -pedestal_height / 2],
            rgba=[0.2, 0.2, 0.22, 1],
            contype=0,
            conaffinity=0,
        )
        mount = self.flange_body.add("body", name="camera_mount", pos=[0, 0, 0.0])
        mount.add(
            "geom",
            name="adapter",
            type="cylinder",
            size=[0.035, 0.008],
            pos=[0, 0, 0.008],
            rgba=[0.15, 0.15, 0.15, 1],
            contype=SCENE_BIT,
            conaffinity=0,
        )
        mount.add(
            "geom",
            name="housing",
            type="box",
            size=[0.045, 0.0125, 0.0125],
            pos=[0, 0, 0.0285],
            rgba=[0.25, 0.25, 0.27, 1],
            contype=SCENE_BIT,
            conaffinity=0,
        )
        # MuJoCo cameras look along their -z with y up; this one looks along the flange's +z
        self.camera = mount.add(
            "camera", name="rgbd", pos=[0, 0, 0.0415], xyaxes=[1, 0, 0, 0, -1, 0], fovy=fovy
        )
        self.fovy = float(fovy)

    def bind(self, physics) -> None:
        """Resolve the indices used at every move (a binding is slow); after compilation."""
        self.bind_arm(physics)
        self.camera_id = int(physics.bind(self.camera).element_id)
        self.lower, self.upper = physics.bind(self.joints).range.T.copy()

    def set_qpos(self, physics, q: np.ndarray) -> None:
        """Put the arm at ``q`` at rest and recompute positions (kinematic motion)."""
        physics.data.qpos[self.qpos_index] = q
        physics.data.qvel[self.dof_index] = 0.0
        physics.forward()

    def qpos(self, physics) -> np.ndarray:
        """The seven joint angles, radians."""
        return physics.data.qpos[self.qpos_index].copy()

    def camera_pose(self, physics) -> np.ndarray:
        """``T_world_camera`` of the camera in OpenCV's convention (from the last forward)."""
        T = np.eye(4)
        T[:3, :3] = physics.data.cam_xmat[self.camera_id].reshape(3, 3)
        T[:3, 3] = physics.data.cam_xpos[self.camera_id]
        return opencv_from_mujoco(T)

    def measure_calibration(self, physics, robot: Robot, num_checks: int = 8) -> Calibration:
        """The DH flange to this camera (OpenCV frame), measured and checked in MuJoCo.

        The base is MuJoCo's link 0 (the DH model's frame 0 coincides with it: joint 1 lies on
        its z-axis at the DH ``d1``); the tool is read at the home configuration; both are
        checked on ``num_checks`` configurations spread over the joint limits to 1e-6 m. The
        arm is left at home.
        """
        rng = np.random.default_rng(0)
        checks = np.vstack([HOME_QPOS, rng.uniform(self.lower, self.upper, (num_checks, 7))])

        def camera_at(q: np.ndarray) -> np.ndarray:
            self.set_qpos(physics, q)
            return self.camera_pose(physics)

        self.set_qpos(physics, HOME_QPOS)  # link 0's pose comes from a kinematics pass
        base = self.base_pose(physics)
        calibration = calibrate(camera_at, robot, checks, base=base, tol_m=1e-6, tol_deg=1e-4)
        self.set_qpos(physics, HOME_QPOS)
        return calibration
