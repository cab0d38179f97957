"""Visual reacher of section 3.9.2: dm_control's two-link reacher seen by its fixed top camera.

Our simulated stand-in for the real UR10 reacher: two joints under 2-D control, images are the
only model input and the joint angles are recorded for evaluation only. The suite's target is
hidden (the task is image-to-image reaching, the goal is an image) and the links are drawn
thicker so they cover pixels at 64x64; drawing sizes change neither masses nor inertias, which
MuJoCo computed when the model compiled.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control
from dm_control.suite import reacher as suite_reacher

from robossl.validation import PositiveInt, validated
from robossl_ssm.simulators import Duration, RandomState, to_gray

__all__ = ["VisualReacher", "make_reacher"]

_DRAWN_RADIUS = {"arm": 0.022, "hand": 0.022, "finger": 0.03}


class VisualReacher(suite_reacher.Reacher):
    """Reacher with the target hidden, observed by the top camera."""

    state_names = ("shoulder", "wrist", "shoulder_velocity", "wrist_velocity")

    def __init__(self, image_size: int, random=None):
        super().__init__(target_size=suite_reacher._BIG_TARGET, random=random)
        self._image_size = image_size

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


@validated
def make_reacher(
    random_state: RandomState = None,
    action_repeat: PositiveInt = 5,
    image_size: PositiveInt = 64,
    time_limit: Duration = float("inf"),
) -> control.Environment:
    """Build a fresh visual reacher environment.

    Args:
        random_state: seed or RandomState of the initial joint angles.
        action_repeat: physics steps (of 0.02 s) per action and frame.
        image_size: side of the square grayscale image.
        time_limit: episode length in seconds (infinite: the caller decides when to stop).

    Returns:
        A ``dm_env.Environment`` with observations ``image`` and ``state``.
    """
    physics = suite_reacher.Physics.from_xml_string(*suite_reacher.get_model_and_assets())
    # Software (Mesa) shadow maps cost ~10x a 64x64 frame; drawn without shadows.
    physics.model.light_castshadow[:] = 0
    task = VisualReacher(image_size, random=random_state)
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=action_repeat)
