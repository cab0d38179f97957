"""A tiny simulator and episode functions the spawned workers of tests/core/test_sim.py import.

They live in a plain module on the test path (not in a test module, which pytest imports
under a name a spawned worker cannot import).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from robossl.errors import ConfigError


class Counter:
    """An 'environment' whose episodes are a pure function of their seed."""

    def __init__(self, scale: float = 1.0, pid_dir: str | None = None):
        self.scale = scale
        if pid_dir is not None:
            Path(pid_dir, f"{os.getpid()}.pid").write_text(str(os.getpid()))


def make_counter(scale: float = 1.0, pid_dir: str | None = None) -> Counter:
    return Counter(scale, pid_dir)


def keep(env: Counter) -> Counter:
    return env


def draw(env: Counter, seed: int) -> float:
    return env.scale * float(np.random.default_rng(seed).standard_normal())


def threads(env: Counter, item: int) -> str:
    return os.environ.get("OMP_NUM_THREADS", "")


def fail_on_three(env: Counter, item: int) -> int:
    if item == 3:
        raise ZeroDivisionError("episode three divides by zero")
    return item


def refuse(env: Counter, item: int) -> int:
    raise ConfigError("evaluators.x.target='moon' is no object of this scene; use 'plates'")


def slow(env: Counter, item: int) -> int:
    time.sleep(0.2)
    return item


def stuck(env: Counter, item: int) -> int:
    """An episode that never ends: only its parent's death or a signal ends the worker."""
    time.sleep(3600)
    return item
