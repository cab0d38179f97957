"""robossl-ggik: generative graphical inverse kinematics (dissertation chapter 4).

Importing the package is cheap: ``solve`` loads the model code on its first call, so users
of ``robossl_ggik.robots`` or ``robossl_ggik.kinematics`` never pay for the networks.
"""

from __future__ import annotations

__all__ = ["solve"]


def solve(
    robot,
    goals,
    num_samples: int = 32,
    keep: int = 32,
    refine: bool = False,
    checkpoint=None,
    **kwargs,
):
    """Sample IK solutions with GGIK; see :func:`robossl_ggik.api.solve` for the arguments."""
    from robossl_ggik.api import solve as _solve

    return _solve(robot, goals, num_samples, keep, refine, checkpoint, **kwargs)
