"""The retrieval's shape (section 5.3.1 "Retrieving"): which poses, how fast, how compliant.

What the robot records while it retrieves is, reversed, what the policy learns to do, so
three details decide what the demonstrations teach:

- **The clearance pose has a fixed orientation.** Section 5.3.1 samples the clearance pose
  "around a set fixed pose": only its translation is random. Keeping the grasp's
  orientation there instead would start every placing rollout already turned to the place
  angle, and the policy would never have to find it.
- **Legs last as long as their motion needs.** Each leg's duration comes from a set
  translational and angular speed of the reference, so a retrieval lasts longer when its
  clearance pose is farther, and the demonstrations vary in length as a real robot's do.
  The default 0.15 m/s keeps a retrieval about as long as the fixed 2 x 1.2 s it replaced
  (~12 place moves). A pace like the dissertation's (~24 moves, 29.41 steps with the
  release, section 5.4.3) is ``speed=0.08``; in this simulator it misplaces several times
  more retrievals, since the plate creeps in the soft-contact grasp for longer
  (plugins/pvp/docs/results.md has the counts).
- **Rotational compliance only on the leg to the pregrasp.** There the wrist may turn to
  follow the object out of its contact constraints; from the pregrasp on, the arm is stiff,
  so the wrist does not drift on the way to the clearance pose.

:func:`retrieval_legs` turns a grasp pose and a sampled clearance translation into the
list of :class:`Leg` that :meth:`~robossl_pvp.collection.Collector._retrieve` servos through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from robossl.errors import ConfigError
from robossl_pvp.control import ROTATION_COMPLIANT, STIFF, Stiffness

__all__ = ["CLEARANCE_ORIENTATION", "Leg", "RetrievalConfig", "nearer_turn", "retrieval_legs"]

#: The clearance pose's orientation, the one every retrieval ends in whatever the grasp:
#: approach axis (grip-site z) straight down, closing axis (x) along the world y. Plates
#: stand in the rack's slots with their faces across y, so a top grasp closes roughly along
#: y; the grasp differs from this by its tilt and yaw, which the policy has to find.
CLEARANCE_ORIENTATION = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class Leg:
    """One servo segment of the retrieval: goal pose, stiffness, duration (s)."""

    goal: np.ndarray
    stiffness: Stiffness
    duration: float


@dataclass(frozen=True)
class RetrievalConfig:
    """Pace and compliance of the retrieval.

    Attributes:
        speed: translational speed of the reference (m/s); a leg of ``d`` metres takes
            ``d / speed`` seconds at least.
        angular_speed: rotational speed of the reference (rad/s); a leg turning ``a``
            radians takes ``a / angular_speed`` seconds at least.
        min_duration: shortest leg (s), so even a tiny leg is a smooth motion.
        fixed_orientation: end at :data:`CLEARANCE_ORIENTATION` (section 5.3.1); False
            keeps the grasp's orientation (the earlier behaviour, for comparison).
    """

    speed: float = 0.15
    angular_speed: float = math.radians(30.0)
    min_duration: float = 0.4
    fixed_orientation: bool = True

    def __post_init__(self):
        for name in ("speed", "angular_speed", "min_duration"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ConfigError(f"RetrievalConfig.{name} must be finite and > 0, got {value}")

    def duration(self, start: np.ndarray, goal: np.ndarray) -> float:
        """Seconds for a leg from ``start`` to ``goal`` (both (4, 4)) at the set speeds."""
        distance = float(np.linalg.norm(goal[:3, 3] - start[:3, 3]))
        turn = Rotation.from_matrix(start[:3, :3].T @ goal[:3, :3]).magnitude()
        return max(self.min_duration, distance / self.speed, float(turn) / self.angular_speed)


def retrieval_legs(
    grasp_pose: np.ndarray,
    pregrasp_offset: float,
    clearance_position: np.ndarray,
    config: RetrievalConfig,
) -> list[Leg]:
    """The two legs of a retrieval: to the pregrasp (wrist compliant), to the clearance (stiff).

    Args:
        grasp_pose: the grip site where the object is held, ``(4, 4)`` world frame.
        pregrasp_offset: the pregrasp's distance back along the approach axis (m).
        clearance_position: the sampled clearance translation, ``(3,)`` world frame.
        config: pace and orientation.
    """
    pregrasp = grasp_pose.copy()
    pregrasp[:3, 3] -= pregrasp_offset * grasp_pose[:3, 2]
    clearance = np.eye(4)
    clearance[:3, :3] = CLEARANCE_ORIENTATION if config.fixed_orientation else grasp_pose[:3, :3]
    clearance[:3, 3] = clearance_position
    return [
        Leg(pregrasp, ROTATION_COMPLIANT, config.duration(grasp_pose, pregrasp)),
        Leg(clearance, STIFF, config.duration(pregrasp, clearance)),
    ]


def nearer_turn(pose: np.ndarray, turned: np.ndarray) -> bool:
    """Whether ``turned`` (the grasp turned half a turn) is nearer the clearance orientation
    than ``pose``: the jaws are symmetric, so the robot grasps with the turn it has to
    rotate less from on its way to (and, reversed, from) the clearance pose."""

    def angle(p: np.ndarray) -> float:
        return float(Rotation.from_matrix(CLEARANCE_ORIENTATION.T @ p[:3, :3]).magnitude())

    return angle(turned) < angle(pose)
