"""robossl-ggik: generative graphical inverse kinematics (dissertation chapter 4).

The CVAE, its data sets, evaluators and ``robossl_ggik.solve``; the robots, kinematics and
the local IK solver it samples and refines for are the robot library's (``robossl_robots``).
Importing the package is cheap: ``robossl_ggik.solve`` (:func:`robossl_ggik.solver.solve`)
loads the model code on first use.
"""

from __future__ import annotations

from typing import Any

__all__ = ["solve"]


def __getattr__(name: str) -> Any:
    if name == "solve":
        from robossl_ggik.solver import solve

        return solve
    raise AttributeError(f"module 'robossl_ggik' has no attribute {name!r}")
