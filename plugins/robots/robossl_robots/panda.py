"""The Franka Panda arm as a composer entity, built from robosuite's MJCF and meshes.

robosuite 1.5.2 ships the arm (``robots/panda/robot.xml``: 7 joints, ``motor`` actuators,
link meshes) and its parallel-jaw gripper (``grippers/panda_gripper.xml``) under the MIT
licence. Its Python package is never imported: its ``__init__`` needs dependencies whose pins
clash with this environment, so the wheel is installed with ``--no-deps`` by this
distribution's ``install.sh`` and only its asset files are located through the installed
distribution's metadata.

:class:`PandaArm` is the arm every chapter builds on: PvP adds the gripper and its sensors,
PhotoBot a camera on the flange. It owns what both need from the arm: its joints, link 0 (the
DH model's frame 0), the flange body, and one collision check.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import mujoco
import numpy as np
from dm_control import composer, mjcf

from robossl.errors import ConfigError

__all__ = ["INSTALL_HINT", "PandaArm", "panda_arm_xml", "panda_gripper_xml"]

INSTALL_HINT = "bash plugins/robots/install.sh (pip install --no-deps robosuite==1.5.2)"
_ASSETS = "robosuite/models/assets"


def panda_arm_xml() -> Path:
    """Path of robosuite's Panda arm MJCF (meshes beside it)."""
    return _asset("robots/panda/robot.xml")


def panda_gripper_xml() -> Path:
    """Path of robosuite's Panda gripper MJCF (meshes beside it)."""
    return _asset("grippers/panda_gripper.xml")


def _asset(relative: str) -> Path:
    try:
        distribution = importlib.metadata.distribution("robosuite")
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            "the Panda is built from the Franka Panda MJCF and meshes of the robosuite wheel, "
            f"which is not installed; install its asset files with: {INSTALL_HINT}"
        ) from None
    path = Path(str(distribution.locate_file(f"{_ASSETS}/{relative}")))
    if not path.is_file():
        raise ConfigError(
            f"robosuite is installed but {path} is missing (another robosuite version?); "
            f"reinstall with: {INSTALL_HINT}"
        )
    return path


class PandaArm(composer.Entity):
    """robosuite's Panda arm; subclasses add what they hold at the flange in their ``_build``.

    Attributes:
        joints: the seven arm joints.
        base_body: link 0 (the DH model's base frame).
        flange_body: ``right_hand``, where a gripper or a camera is mounted.
    """

    def _build(self):
        root = self._mjcf_root = mjcf.from_path(str(panda_arm_xml()))
        root.model = "panda"
        self.joints = [root.find("joint", f"joint{i}") for i in range(1, 8)]
        self.base_body = root.find("body", "link0")
        self.flange_body = root.find("body", "right_hand")

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The arm and whatever a subclass attached to it."""
        return self._mjcf_root

    def bind_arm(self, physics) -> None:
        """Resolve the arm's indices once after compilation (a binding is slow)."""
        bound = physics.bind(self.joints)
        self.qpos_index = np.array(bound.qposadr)
        self.dof_index = np.array(bound.dofadr)
        self.base_id = int(physics.bind(self.base_body).element_id)
        colliding = [g for g in self._mjcf_root.find_all("geom") if colliding_geom(g)]
        self._collides = np.zeros(physics.model.ngeom, dtype=bool)
        self._collides[physics.bind(colliding).element_id] = True

    def base_pose(self, physics) -> np.ndarray:
        """World pose of link 0 (from the last kinematics pass)."""
        T = np.eye(4)
        T[:3, :3] = physics.data.xmat[self.base_id].reshape(3, 3)
        T[:3, 3] = physics.data.xpos[self.base_id]
        return T

    def in_collision(self, physics, q: np.ndarray) -> bool:
        """Whether the arm (and what it holds) at joint angles ``q`` penetrates anything.

        Runs kinematics and collision detection only, then restores the state exactly
        (``mj_forward`` of the saved positions), so a planner may call it between steps.
        """
        model, data = physics.model.ptr, physics.data.ptr
        saved = data.qpos.copy()
        data.qpos[self.qpos_index] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        hit = False
        mine = self._collides
        for i in range(data.ncon):
            contact = data.contact[i]
            if (mine[contact.geom1] or mine[contact.geom2]) and contact.dist < 0:
                hit = True
                break
        data.qpos[:] = saved
        mujoco.mj_forward(model, data)
        return hit


def colliding_geom(geom) -> bool:
    """Whether an MJCF geom takes part in collisions (MuJoCo defaults: contype, conaffinity 1)."""
    contype = 1 if geom.contype is None else geom.contype
    conaffinity = 1 if geom.conaffinity is None else geom.conaffinity
    return bool(contype or conaffinity)
