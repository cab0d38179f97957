"""The Franka Panda holding an RGB-D camera, and its calibration against GGIK's DH Panda.

The arm is robosuite's Panda MJCF with its meshes (the chapter-5 assets, read from the
installed robosuite wheel without importing robosuite, whose ``__init__`` needs packages
pinned against this environment). Instead of the gripper, a RealSense-sized camera housing
(90 x 25 x 25 mm) sits on the flange with the MuJoCo camera at its front face, looking along
the flange's approach axis. Its actuators are removed: the camera is positioned
kinematically (joint angles set and the kinematics recomputed), which is all a camera needs
and keeps every view exactly at the IK solution.

GGIK (chapter 4) solves IK for the DH Panda, whose poses are the flange in link 0's frame.
``T_world_camera(q) = base @ FK(q) @ tool`` with two constant transforms; :func:`calibrate`
measures them from MuJoCo and checks that they explain other configurations to a micrometre
(they would not if robosuite's joint zeros or link offsets differed from the DH table).
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch
from dm_control import composer, mjcf

from robossl.errors import ConfigError
from robossl_photobot.camera import opencv_from_mujoco, pose_error
from robossl_photobot.entities.base import SCENE_BIT

__all__ = ["HOME_QPOS", "Calibration", "PandaCamera", "calibrate", "panda_xml"]

_INSTALL_HINT = "pip install --no-deps robosuite==1.5.2"

#: The start of every episode: the camera at about (0.4, 0, 1.1) m looking at the scene's
#: centre (an IK solution of ``look_at`` rounded to 1e-4 rad; the studio's initial view).
HOME_QPOS = np.array([0.0599, -0.6457, 0.0009, -2.8647, 0.1908, 3.4456, 2.1957])


def panda_xml() -> Path:
    """robosuite's Panda arm MJCF (meshes beside it), located through package metadata."""
    relative = "robosuite/models/assets/robots/panda/robot.xml"
    try:
        path = Path(str(importlib.metadata.distribution("robosuite").locate_file(relative)))
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            "photobot.studio builds its Panda from the robosuite wheel's MJCF and meshes, "
            f"which is not installed; install the asset files with: {_INSTALL_HINT}"
        ) from None
    if not path.is_file():
        raise ConfigError(
            f"robosuite is installed but {path} is missing; reinstall: {_INSTALL_HINT}"
        )
    return path


class PandaCamera(composer.Entity):
    """robosuite's Panda on a pedestal with an RGB-D camera on its flange.

    Args:
        fovy: the camera's vertical field of view, degrees (58: a RealSense D435's depth
            stream; the intrinsics follow from it and the image size).
        pedestal_height: height of the arm's base above the floor, metres.

    Attributes:
        camera: the MJCF camera element.
        joints: the seven arm joints.
        base_body: link 0 (GGIK's base frame).
    """

    def _build(self, fovy: float = 58.0, pedestal_height: float = 0.6):
        root = self._mjcf_root = mjcf.from_path(str(panda_xml()))
        root.model = "panda"
        for actuator in list(root.actuator.all_children()):
            actuator.remove()
        self.joints = [root.find("joint", f"joint{i}") for i in range(1, 8)]
        for geom in root.find_all("geom"):
            if geom.contype is None and geom.conaffinity is None:  # the collision meshes
                geom.contype, geom.conaffinity = SCENE_BIT, 0
        self.base_body = root.find("body", "link0")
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
        hand = root.find("body", "right_hand")
        mount = hand.add("body", name="camera_mount", pos=[0, 0, 0.0])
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

    @property
    def mjcf_model(self):
        """The arm, its pedestal and the camera."""
        return self._mjcf_root

    def bind(self, physics) -> None:
        """Resolve the indices used at every move (a binding is slow); after compilation."""
        self.qpos_index = np.array(physics.bind(self.joints).qposadr)
        self.dof_index = np.array(physics.bind(self.joints).dofadr)
        self.camera_id = int(physics.bind(self.camera).element_id)
        self.base_id = int(physics.bind(self.base_body).element_id)
        self.lower, self.upper = physics.bind(self.joints).range.T.copy()
        self.geom_ids = np.array(
            [physics.bind(g).element_id for g in self._mjcf_root.find_all("geom")]
        )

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

    def base_pose(self, physics) -> np.ndarray:
        """World pose of link 0."""
        T = np.eye(4)
        T[:3, :3] = physics.data.xmat[self.base_id].reshape(3, 3)
        T[:3, 3] = physics.data.xpos[self.base_id]
        return T

    def in_collision(self, physics, q: np.ndarray) -> bool:
        """Whether the arm or camera at ``q`` touches the scene; restores nothing (callers
        set the configuration they keep afterwards)."""
        model, data = physics.model.ptr, physics.data.ptr
        data.qpos[self.qpos_index] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return bool(data.ncon)


@dataclass(frozen=True)
class Calibration:
    """``T_world_camera(q) = base @ FK(q) @ tool`` (OpenCV camera frame).

    Attributes:
        base: ``(4, 4)`` GGIK's base frame (link 0) in the world.
        tool: ``(4, 4)`` the OpenCV camera frame in GGIK's flange frame.
        residual_m, residual_deg: the largest disagreement with MuJoCo over the check
            configurations.
    """

    base: np.ndarray
    tool: np.ndarray
    residual_m: float
    residual_deg: float

    def camera_pose(self, flange: np.ndarray) -> np.ndarray:
        """World camera pose of a GGIK flange pose."""
        return self.base @ flange @ self.tool

    def flange_goal(self, T_world_camera: np.ndarray) -> np.ndarray:
        """The GGIK flange goal that puts the camera at ``T_world_camera``."""
        return np.linalg.inv(self.base) @ T_world_camera @ np.linalg.inv(self.tool)


def calibrate(
    physics, arm: PandaCamera, robot, num_checks: int = 8, tol_m: float = 1e-6
) -> Calibration:
    """Measure ``base`` and ``tool`` of :class:`Calibration` and check them.

    The base is MuJoCo's link 0 (the DH model's frame 0 coincides with it: joint 1 lies on
    its z-axis at the DH ``d1``); the tool is read at the home configuration; both are
    then checked on ``num_checks`` configurations spread over the joint limits. The arm is
    left at home.

    Raises:
        ConfigError: the transforms do not explain every check configuration to ``tol_m``.
    """
    rng = np.random.default_rng(0)
    checks = np.vstack([HOME_QPOS, rng.uniform(arm.lower, arm.upper, (num_checks, 7))])
    fk = robot.fk(torch.as_tensor(checks)).numpy()
    poses = []
    for q in checks:
        arm.set_qpos(physics, q)
        poses.append(arm.camera_pose(physics))
    base = arm.base_pose(physics)
    tool = np.linalg.inv(base @ fk[0]) @ poses[0]
    errors = np.array([pose_error(base @ f @ tool, p) for f, p in zip(fk, poses, strict=True)])
    arm.set_qpos(physics, HOME_QPOS)
    calibration = Calibration(base, tool, float(errors[:, 0].max()), float(errors[:, 1].max()))
    if calibration.residual_m > tol_m or calibration.residual_deg > 1e-4:
        raise ConfigError(
            "the studio's Panda does not match GGIK's DH Panda up to constant base and tool "
            f"transforms (residual {calibration.residual_m * 1e3:.4f} mm, "
            f"{calibration.residual_deg:.2e} deg); its joint zeros or link offsets differ"
        )
    return calibration
