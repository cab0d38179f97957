"""The obstruction protocols of the MPC experiments (section 3.9.2, Figs. 3.10-3.11).

- Fig. 3.10: occlusions appear ``N_o`` times for ``D`` consecutive frames each, at uniformly
  drawn steps (setting ``No<N_o>_D<D>``).
- Fig. 3.11: ``[c, o]`` alternates ``c`` unobstructed and ``o`` obstructed frames for the whole
  episode (setting ``alt<c>_<o>``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Protocol", "alternating_steps", "occlusion_steps"]


def occlusion_steps(count: int, duration: int, steps: int, rng: np.random.Generator) -> set[int]:
    """Steps occluded when ``count`` occlusions of ``duration`` frames start uniformly at random."""
    if count == 0 or duration == 0:
        return set()
    starts = rng.choice(steps - duration + 1, size=min(count, steps - duration + 1), replace=False)
    return {int(s) + d for s in starts for d in range(duration)}


def alternating_steps(clean: int, obstructed: int, steps: int) -> set[int]:
    """Steps occluded when ``clean`` unobstructed and ``obstructed`` obstructed frames alternate,
    starting with the unobstructed ones (Fig. 3.11)."""
    return {k for k in range(steps) if k % (clean + obstructed) >= clean}


@dataclass(frozen=True)
class Protocol:
    """One occlusion setting: its name, ``N_o`` and ``D`` (for the tables), and, for the
    alternating protocol, its ``(clean, obstructed)`` pattern."""

    name: str
    count: int
    duration: int
    pattern: tuple[int, int] | None = None

    def occluded(self, steps: int, stream: np.random.Generator) -> set[int]:
        if self.pattern is not None:
            return alternating_steps(*self.pattern, steps)
        return occlusion_steps(self.count, self.duration, steps, stream)
