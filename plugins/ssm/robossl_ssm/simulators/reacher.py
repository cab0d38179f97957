"""Visual reacher of section 3.9.2: dm_control's two-link reacher seen by its fixed top camera.

Our simulated stand-in for the real UR10 reacher: two joints under 2-D control, images are the
only model input and the joint angles are recorded for evaluation only. The suite's target is
hidden (the task is image-to-image reaching, the goal is an image) and the links are drawn
thicker so they cover pixels at 64x64; drawing sizes change neither masses nor inertias, which
MuJoCo computed when the model compiled.

Two control modes:

- ``torque`` (the suite's): the actions are motor torques, 0.1 s per frame by default.
- ``velocity`` (the dissertation's UR10, which took joint-velocity commands): the actions are
  joint velocities in rad/s, tracked by MuJoCo velocity servos (``force = kv (u - qdot)``).
  The servo's time constant (under a millisecond) is far below the 0.02 s physics step, so
  the implicit integrator is used: explicit Euler would be unstable at that gain. With
  ``action_repeat: 25`` a frame is 0.5 s, as the UR10's.
"""

from __future__ import annotations

import collections
from typing import Literal
from xml.etree import ElementTree

import numpy as np
from dm_control.rl import control
from dm_control.suite import reacher as suite_reacher

from robossl.validation import PositiveFloat, PositiveInt, validated
from robossl_ssm.simulators import Duration, RandomState, to_gray

__all__ = ["VisualReacher", "make_reacher"]

_DRAWN_RADIUS = {"arm": 0.022, "hand": 0.022, "finger": 0.03}
#: Velocity-servo gain (N m s/rad). 100 times the joints' damping of 0.01, so the servo tracks
#: the command to within 1 % in steady state.
_SERVO_GAIN = 1.0


class VisualReacher(suite_reacher.Reacher):
    """Reacher with the target hidden, observed by the top camera."""

    state_names = ("shoulder", "wrist", "shoulder_velocity", "wrist_velocity")

    def __init__(self, image_size: int, random=None, limit_guard: float | None = None):
        super().__init__(target_size=suite_reacher._BIG_TARGET, random=random)
        self._image_size = image_size
        self._limit_guard = limit_guard

    def before_step(self, action, physics) -> None:
        """Apply the action; velocity commands are first held inside the joint limits.

        A servo driving a joint into its limit pushes it far through MuJoCo's soft limit (the
        arm is light, the servo stiff), so, as a robot controller's joint-limit guard, each
        commanded velocity is bounded by what reaches the limit in ``limit_guard`` seconds
        (one control step).
        """
        if self._limit_guard is not None:
            model = physics.model
            joints = model.actuator_trnid[:, 0]
            q = physics.data.qpos[model.jnt_qposadr[joints]]
            low, high = model.jnt_range[joints].T
            limited = model.jnt_limited[joints].astype(bool)
            action = np.where(
                limited,
                np.clip(action, (low - q) / self._limit_guard, (high - q) / self._limit_guard),
                action,
            )
        super().before_step(action, physics)

    def initialize_episode(self, physics) -> None:
        """Random joint angles (the suite's), then hide the target and thicken the links."""
        super().initialize_episode(physics)
        physics.named.model.geom_rgba["target", 3] = 0.0
        for geom, radius in _DRAWN_RADIUS.items():
            physics.named.model.geom_size[geom, 0] = radius

    def get_observation(self, physics) -> collections.OrderedDict:
        """Image for learning; ``[shoulder, wrist, d shoulder, d wrist]`` for evaluation."""
        qpos = physics.named.data.qpos[["shoulder", "wrist"]].copy()
        qpos[0] = (qpos[0] + np.pi) % (2 * np.pi) - np.pi
        qvel = physics.named.data.qvel[["shoulder", "wrist"]].copy()
        size = self._image_size
        return collections.OrderedDict(
            image=to_gray(physics.render(size, size, camera_id="fixed")),
            state=np.concatenate([qpos, qvel]),
        )


def _velocity_servo_xml(xml: bytes, max_speed: float) -> bytes:
    """The suite's model with its two motors replaced by velocity servos of ``|u| <= max_speed``."""
    root = ElementTree.fromstring(xml)
    root.find("option").set("integrator", "implicitfast")
    actuators = root.find("actuator")
    for motor in list(actuators):
        actuators.remove(motor)
        ElementTree.SubElement(
            actuators,
            "velocity",
            name=motor.get("name"),
            joint=motor.get("joint"),
            kv=str(_SERVO_GAIN),
            gear="1",  # the suite's default class gears its motors by 0.05
            ctrllimited="true",
            ctrlrange=f"{-max_speed} {max_speed}",
        )
    return ElementTree.tostring(root)


@validated
def make_reacher(
    random_state: RandomState = None,
    action_repeat: PositiveInt = 5,
    image_size: PositiveInt = 64,
    time_limit: Duration = float("inf"),
    control_mode: Literal["torque", "velocity"] = "torque",
    max_speed: PositiveFloat = 1.0,
) -> control.Environment:
    """Build a fresh visual reacher environment.

    Args:
        random_state: seed or RandomState of the initial joint angles.
        action_repeat: physics steps (of 0.02 s) per action and frame.
        image_size: side of the square grayscale image.
        time_limit: episode length in seconds (infinite: the caller decides when to stop).
        control_mode: ``torque`` (the suite's motors, actions in [-1, 1]) or ``velocity``
            (joint-velocity servos, actions in rad/s within ``max_speed``).
        max_speed: joint-velocity bound of the velocity mode (rad/s); unused for torques.

    Returns:
        A ``dm_env.Environment`` with observations ``image`` and ``state``.
    """
    xml, assets = suite_reacher.get_model_and_assets()
    if control_mode == "velocity":
        xml = _velocity_servo_xml(xml, max_speed)
    physics = suite_reacher.Physics.from_xml_string(xml, assets)
    # Software (Mesa) shadow maps cost ~10x a 64x64 frame; drawn without shadows.
    physics.model.light_castshadow[:] = 0
    guard = physics.model.opt.timestep * action_repeat if control_mode == "velocity" else None
    task = VisualReacher(image_size, random=random_state, limit_guard=guard)
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=action_repeat)
