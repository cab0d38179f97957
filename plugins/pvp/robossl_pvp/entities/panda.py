"""The Franka Panda arm with its parallel-jaw gripper, a wrist camera and finger-pad taxels.

The arm is the robot library's :class:`~robossl_robots.panda.PandaArm` (robosuite's MJCF
with meshes), the gripper robosuite's too: seven
joints driven by ``motor`` actuators (the impedance controller of :mod:`robossl_pvp.control`
writes joint torques) and two fingers driven by position actuators. Three changes to the
files as shipped, each for a physical reason:

* the fingers are coupled (``q1 = -q2``, an equality constraint) as the real gripper's are
  by its mechanism: they close symmetrically about the hand, so a hand that is not centred
  on an object pushes the object towards its centre line, which a stiff arm resists;
* the finger position gains are raised so a closed command saturates the actuators' 20 N
  force limit whatever the object's thickness (robosuite's gain gives ~6 N on a 12 mm plate:
  too little to hold it), so the grip force is a constant of the hand, not of the object:
  20 N from 2 mm up (a gain of 4000 N/m reached it only from ~10 mm: the table setting's
  5-6 mm cup and bowl walls were squeezed with 11-13 N and bowls fell; plates are >= 10 mm,
  so their grasps are unchanged, the failure-physics tests to the 0.01 mm);
* the finger pads keep the only contacts with objects (the finger meshes behind them
  collide with the scene but not with objects, see :data:`OBJECT_CONTYPE`), so everything
  that holds an object is what the tactile image sees;
* a wrist RGB camera on the hand, looking along the approach axis past the fingers.
"""

from __future__ import annotations

import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable

from robossl_robots.panda import PandaArm, panda_gripper_xml

__all__ = ["OBJECT_CONTYPE", "Panda", "PandaObservables", "DataReading"]

#: Collision bit of objects: they collide with bit-1 geoms (arm, hand, pads, rack, table)
#: and with each other, but not with the finger meshes (contype 0, conaffinity 1).
OBJECT_CONTYPE = 2

#: A home configuration above the table with the gripper pointing down.
HOME_QPOS = np.array([0.0, -0.25, 0.0, -2.3, 0.0, 2.05, np.pi / 4])

_FINGER_KP = 20000.0
_FINGER_OPEN = 0.04  # joint travel of each finger, metres


class DataReading(observable.Observable):
    """Entries of a ``physics.data`` array, resolved once per episode, read without a binding.

    A bound read of a dirty ``mjcf.Physics`` runs ``forward()`` first; the controller writes
    ``physics.data`` directly, so the observables read it directly too.
    """

    def __init__(self, field: str, elements, attribute: str, update_interval=1):
        super().__init__(update_interval, None, None, None, None)
        self._field, self._elements, self._attribute = field, list(elements), attribute

    def _callable(self, physics):
        index = np.asarray(getattr(physics.bind(self._elements), self._attribute)).ravel()
        data = physics.data
        return lambda: getattr(data, self._field)[index].copy()


class Panda(PandaArm):
    """robosuite's Panda arm with its gripper attached at the flange."""

    def _build(self, wrist_camera_fovy: float = 70.0):
        super()._build()
        gripper = mjcf.from_path(str(panda_gripper_xml()))
        gripper.model = "hand"
        flange = self.flange_body.add("site", name="flange")
        flange.attach(gripper)
        self.motors = [self._mjcf_root.find("actuator", f"torq_j{i}") for i in range(1, 8)]
        self.fingers = [gripper.find("joint", f"finger_joint{i}") for i in (1, 2)]
        gripper.equality.add(
            "joint", joint1=self.fingers[0], joint2=self.fingers[1], polycoef=[0, -1, 0, 0, 0]
        )
        self.finger_actuators = list(gripper.actuator.all_children())
        for actuator in self.finger_actuators:
            actuator.kp = _FINGER_KP
        self.pads = [gripper.find("geom", f"finger{i}_pad_collision") for i in (1, 2)]
        for pad in self.pads:
            pad.friction = [1.0, 0.005, 0.0001]  # objects carry the friction (priority)
        self.grip_site = gripper.find("site", "grip_site")
        for site in gripper.find_all("site"):  # robosuite's markers would show in the images
            site.rgba = [0, 0, 0, 0]
        hand = gripper.find("body", "right_gripper")
        # MuJoCo cameras look along their -z; this one sits beside the fingers on the hand
        # and looks along the approach axis (+z of the hand), fingers at the image's bottom.
        self.wrist_camera = hand.add(
            "camera",
            name="wrist",
            pos=[0.0, -0.075, 0.04],
            xyaxes=[1, 0, 0, 0, -0.97, 0.25],
            fovy=wrist_camera_fovy,
        )

    def _build_observables(self) -> PandaObservables:
        return PandaObservables(self)

    def bind_indices(self, physics) -> None:
        """Resolve the indices the controller and the readings use (a binding is slow).

        Called by the task's ``after_compile``, which composer runs before the entities'.
        """
        self.bind_arm(physics)
        self.motor_index = np.array(physics.bind(self.motors).element_id)
        self.motor_range = physics.bind(self.motors).ctrlrange.copy()
        self.finger_ctrl_index = np.array(physics.bind(self.finger_actuators).element_id)
        self.finger_qpos_index = np.array(physics.bind(self.fingers).qposadr)
        self.grip_site_id = int(physics.bind(self.grip_site).element_id)
        self.pad_ids = np.array(physics.bind(self.pads).element_id)

    def command_gripper(self, physics, closure: float) -> None:
        """Finger targets for a closure in [0, 1] (0 open, 1 closed), into ``physics.data``."""
        opening = _FINGER_OPEN * (1.0 - float(np.clip(closure, 0.0, 1.0)))
        physics.data.ctrl[self.finger_ctrl_index] = [opening, -opening]

    def command_torques(self, physics, tau: np.ndarray) -> None:
        """Joint torques, clipped to the motors' limits, into ``physics.data``."""
        low, high = self.motor_range.T
        physics.data.ctrl[self.motor_index] = np.clip(tau, low, high)

    def set_arm_qpos(self, physics, qpos: np.ndarray, gripper_closure: float = 0.0) -> None:
        """Put the arm at ``qpos`` at rest, fingers at the position of ``gripper_closure``."""
        data = physics.data
        data.qpos[self.qpos_index] = qpos
        data.qvel[self.dof_index] = 0.0
        opening = _FINGER_OPEN * (1.0 - gripper_closure)
        data.qpos[self.finger_qpos_index] = [opening, -opening]
        self.command_gripper(physics, gripper_closure)
        self.command_torques(physics, np.zeros(7))

    def gripper_width(self, physics) -> float:
        """Distance between the fingers' joint positions (0 closed, 0.08 open), metres."""
        q = physics.data.qpos[self.finger_qpos_index]
        return float(q[0] - q[1])


class PandaObservables(composer.Observables):
    """What the robot senses: its joints, gripper opening and the wrist camera."""

    @composer.observable
    def wrist_rgb(self) -> observable.MJCFCamera:
        """The wrist camera's RGB frame (128x128 unless the task configures it)."""
        return observable.MJCFCamera(self._entity.wrist_camera, height=128, width=128)

    @composer.observable
    def arm_qpos(self) -> DataReading:
        """The seven arm joint angles, radians."""
        return DataReading("qpos", self._entity.joints, "qposadr")

    @composer.observable
    def arm_qvel(self) -> DataReading:
        """The seven arm joint velocities, rad/s."""
        return DataReading("qvel", self._entity.joints, "dofadr")

    @composer.observable
    def finger_qpos(self) -> DataReading:
        """The two finger joint positions, metres."""
        return DataReading("qpos", self._entity.fingers, "qposadr")
