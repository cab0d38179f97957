"""Noise-augmented placing rollouts (section 5.3.2, eqs 5.6-5.7).

A pose command ``ΔT`` is a translation ``t`` and a rotation vector ``θ = θ e``. Eq 5.6 adds
``δt ~ N(0, σ_t² I)`` to ``t``; eq 5.7 perturbs angle and axis, ``(θ + δθ)(e + δe)`` with
``δθ ~ N(0, σ_θ²)`` and ``δe ~ N(0, σ_e² I)``. The dissertation gives σ_e as "0.5 cm", but
``e`` is a unit axis without a length unit; we read it as 0.5 on the unit axis, which for the
few-degree rotations of a place step moves the rotation by a fraction of a degree, the
same order as σ_θ.

What is executed and what is recorded (the noise-injection reading of Laskey et al. 2017,
which the section cites): during the first 75 % of the place steps the robot executes the
perturbed command, so it leaves the expert's place trajectory; the *recorded* action of
every step is recomputed as the relative pose from where the robot was commanded to be to
the expert's next pose, i.e. the correction back onto the expert trajectory. After the
noisy steps the recorded corrections are executed as they are, so the episode still ends
at the grasp pose. Without noise the recorded actions are exactly eq 5.4.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["NoiseConfig", "command_to_pose", "perturb", "place_commands", "pose_to_command"]


@dataclass(frozen=True)
class NoiseConfig:
    """The dissertation's noise levels (metres, unitless axis, radians) and noisy share."""

    sigma_t: float = 0.005
    sigma_e: float = 0.5
    sigma_theta: float = math.radians(0.5)
    fraction: float = 0.75

    def noisy_steps(self, num_steps: int) -> int:
        """How many of the first place steps are perturbed (75 % of them, rounded)."""
        return int(round(self.fraction * num_steps))


def pose_to_command(delta: np.ndarray) -> np.ndarray:
    """``(4, 4)`` relative pose -> ``(6,)`` translation and rotation vector (eq 5.4's action)."""
    return np.concatenate([delta[:3, 3], Rotation.from_matrix(delta[:3, :3]).as_rotvec()])


def command_to_pose(command: np.ndarray) -> np.ndarray:
    """``(6,)`` translation and rotation vector -> ``(4, 4)`` relative pose."""
    delta = np.eye(4)
    delta[:3, :3] = Rotation.from_rotvec(command[3:6]).as_matrix()
    delta[:3, 3] = command[:3]
    return delta


def perturb(command: np.ndarray, rng: np.random.Generator, config: NoiseConfig) -> np.ndarray:
    """One pose command with eqs 5.6 and 5.7 applied.

    A command without rotation has no axis; its perturbed rotation is then ``δθ δe``.
    """
    t, rotvec = command[:3], command[3:6]
    theta = float(np.linalg.norm(rotvec))
    axis = rotvec / theta if theta > 1e-12 else np.zeros(3)
    dt = rng.normal(0.0, config.sigma_t, 3)
    de = rng.normal(0.0, config.sigma_e, 3)
    dtheta = rng.normal(0.0, config.sigma_theta)
    return np.concatenate([t + dt, (theta + dtheta) * (axis + de)])


def place_commands(
    place_poses: Sequence[np.ndarray],
    rng: np.random.Generator | None = None,
    config: NoiseConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The commands to execute and the actions to record along a place trajectory (eq 5.3).

    Args:
        place_poses: ``M̄ + 1`` end-effector poses from the clearance pose to the grasp pose.
        rng, config: the noise; None for either gives the plain rollout.

    Returns:
        ``(executed, recorded)``, each ``(M̄, 6)``. Without noise both equal eq 5.4,
        ``ΔT_i = T̄_{M̄-i}^{-1} T̄_{M̄-i-1}``.
    """
    steps = len(place_poses) - 1
    noisy = 0 if rng is None or config is None else config.noisy_steps(steps)
    commanded = np.asarray(place_poses[0], float)
    executed, recorded = np.zeros((steps, 6)), np.zeros((steps, 6))
    for i in range(steps):
        recorded[i] = pose_to_command(np.linalg.inv(commanded) @ place_poses[i + 1])
        executed[i] = perturb(recorded[i], rng, config) if i < noisy else recorded[i]
        commanded = commanded @ command_to_pose(executed[i])
    return executed, recorded
