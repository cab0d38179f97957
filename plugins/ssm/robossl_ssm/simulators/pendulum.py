"""Visual pendulum of section 3.9.1: dm_control's pendulum seen from the side as 64x64 gray.

The dissertation modified Gym's pendulum only by giving the model images instead of the joint
angle and velocity; here the physics is dm_control's suite pendulum (torque input in [-1, 1])
with a side camera added so the whole swing stays in view, and an action repeat of 3.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control
from dm_control.suite import pendulum as suite_pendulum

from robossl.validation import PositiveInt, validated
from robossl_ssm.simulators import Duration, RandomState, to_gray

__all__ = ["VisualSwingUp", "make_pendulum"]

# Looks along +y at the hinge (z = 0.6); at 1.6 m the 45 degree view spans the full swing.
_SIDE_CAMERA = '<camera name="side" pos="0 -1.6 0.6" xyaxes="1 0 0 0 0 1"/>'
# Drawn radii: the suite's 2 cm pole is under a pixel at 64x64. The pole is massless and the
# inertia was fixed at compile time, so this changes the picture, not the dynamics.
_DRAWN_RADIUS = {"pole": 0.04, "mass": 0.08}


class VisualSwingUp(suite_pendulum.SwingUp):
    """The suite's swing-up task observed through a camera; the state is kept for evaluation."""

    state_names = ("angle", "angular_velocity")

    def __init__(self, image_size: int, random=None):
        super().__init__(random=random)
        self._image_size = image_size

    def initialize_episode(self, physics) -> None:
        """Random initial angle (the suite's), links drawn thick enough to see."""
        for geom, radius in _DRAWN_RADIUS.items():
            physics.named.model.geom_size[geom, 0] = radius
        super().initialize_episode(physics)

    def get_observation(self, physics) -> collections.OrderedDict:
        """Image for learning, ``[angle, angular velocity]`` (angle in [-pi, pi)) for evaluation."""
        angle = float(physics.named.data.qpos["hinge"][0])
        angle = (angle + np.pi) % (2 * np.pi) - np.pi
        velocity = float(physics.named.data.qvel["hinge"][0])
        size = self._image_size
        return collections.OrderedDict(
            image=to_gray(physics.render(size, size, camera_id="side")),
            state=np.array([angle, velocity]),
        )


@validated
def make_pendulum(
    random_state: RandomState = None,
    action_repeat: PositiveInt = 3,
    image_size: PositiveInt = 64,
    time_limit: Duration = float("inf"),
) -> control.Environment:
    """Build a fresh visual pendulum environment.

    Args:
        random_state: seed or RandomState of the initial angle (uniform in [-pi, pi)).
        action_repeat: physics steps (of 0.02 s) per action and frame.
        image_size: side of the square grayscale image.
        time_limit: episode length in seconds (infinite: the caller decides when to stop).

    Returns:
        A ``dm_env.Environment`` with observations ``image`` and ``state``.
    """
    xml, assets = suite_pendulum.get_model_and_assets()
    xml = xml.replace(b"<worldbody>", b"<worldbody>" + _SIDE_CAMERA.encode(), 1)
    physics = suite_pendulum.Physics.from_xml_string(xml, assets)
    # Software (Mesa) shadow maps cost ~10x a 64x64 frame; drawn without shadows.
    physics.model.light_castshadow[:] = 0
    task = VisualSwingUp(image_size, random=random_state)
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=action_repeat)
