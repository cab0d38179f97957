"""robossl-ggik: generative graphical inverse kinematics (dissertation chapter 4).

Importing the package is cheap: ``robossl_ggik.solve`` (:func:`robossl_ggik.solver.solve`)
loads the model code on first use, so users of ``robossl_ggik.robots`` or
``robossl_ggik.kinematics`` never pay for the networks.
"""

from __future__ import annotations

from typing import Any

__all__ = ["solve"]


def __getattr__(name: str) -> Any:
    if name == "solve":
        from robossl_ggik.solver import solve

        return solve
    raise AttributeError(f"module 'robossl_ggik' has no attribute {name!r}")
