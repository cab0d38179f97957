"""Simulators of chapter 3 (pendulum, reacher, planar pushing), each a fresh ``dm_env`` per call.

Every environment observes ``"image"`` (64x64 uint8 grayscale from a fixed camera) and
``"state"`` (ground truth for evaluation only; models never see it). Randomness is passed in:
each factory takes ``random_state`` (a seed or ``numpy.random.RandomState``) and
:func:`reseed` restarts it, so one environment can replay many seeded episodes.

Importing this package imports no simulator (and no MuJoCo): the modules load on first use.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from annotated_types import Gt

__all__ = ["Duration", "RandomState", "random_state_of", "reseed", "state_names", "to_gray"]

#: What every factory's ``random_state`` accepts: a seed, a RandomState, or None (fresh).
RandomState = int | np.random.RandomState | None
#: Seconds > 0, infinity allowed (an episode without a time limit).
Duration = Annotated[float, Gt(0)]

# ITU-R BT.601 luma weights: the usual RGB -> grayscale conversion.
_LUMA = np.array([0.299, 0.587, 0.114])


def to_gray(rgb: np.ndarray) -> np.ndarray:
    """Convert an ``(H, W, 3)`` uint8 render to ``(H, W)`` uint8 luma."""
    return np.clip(rgb.astype(np.float64) @ _LUMA + 0.5, 0, 255).astype(np.uint8)


def random_state_of(env: Any) -> np.random.RandomState:
    """The RandomState that drives ``env``'s episode initialisation."""
    state = getattr(env, "random_state", None)
    return state if state is not None else env.task.random


def state_names(env: Any) -> list[str]:
    """Names of the columns of ``observation["state"]`` (declared by each task)."""
    return list(env.task.state_names)


def reseed(env: Any, seed: int) -> None:
    """Restart the randomness of ``env`` so the next ``reset`` is a function of ``seed``."""
    random_state_of(env).seed(seed)
