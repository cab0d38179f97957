"""Uninterrupted PvP collection: cycles chained on one scene until a person must step in.

:func:`run_cycles` resets the scene once, then runs :meth:`Collector.run_cycle` again and
again on whatever state the last cycle left: each cycle picks an object where the camera
sees it, places it back by reversing its retrieval, lets go and looks again, so a plate put
back a centimetre off is picked from there next time. After every cycle the robot checks,
on its own signals, whether it can go on (:data:`INTERVENTIONS`):

- ``stuck_in_gripper``: after letting go, a pad still feels contact or the fingers did not
  open (gripper width);
- ``object_lost``: an object the first view saw is no longer seen (off the table, or out of
  the camera's view);
- ``object_out_of_place``: the camera sees an object farther than ``place_tolerance`` from
  where the first view saw its top (where it belongs): the robot cannot pick it from a place it
  should not be and place it where it should (that needs a policy, not a reversal);
- ``no_graspable_target``: ``max_pick_failures`` cycles in a row found no grasp it could
  reach (``no_grasp``, ``ik_failed``, ``planning_failed``).

Then a person intervenes (:meth:`~robossl_pvp.tasks.base.PvpTask.put_back`: the
simulator's hands put every object back into its goal and the arm home) and the cycles go
on. The simulator's true state only scores: whether the picked object is in its goal
(``sim_in_goal``) and how many objects are out of their goals after the cycle.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from robossl.sim import episode_seed
from robossl_pvp.collection import Collector

__all__ = ["INTERVENTIONS", "CycleRecord", "run_cycles"]

INTERVENTIONS = ("stuck_in_gripper", "object_lost", "object_out_of_place", "no_graspable_target")
"""What a person has to fix, in the order the robot checks for it."""

_PICK_FAILURES = ("no_grasp", "ik_failed", "planning_failed")


@dataclass(frozen=True)
class CycleRecord:
    """One cycle of an uninterrupted run.

    Attributes:
        cycle: its index in the run.
        outcome: ``"kept"`` (a demo the robot keeps), ``"discarded"`` (the robot drops the
            demo and goes on) or ``"intervention"`` (a person had to fix the scene).
        cause: the episode's cause (:data:`~robossl_pvp.collection.CAUSES`; None when kept).
        intervention: one of :data:`INTERVENTIONS`, or None.
        detail: the robot's reason, in words.
        object: the simulator's name of the object grasped (scoring only), or None.
        sim_in_goal: the simulator's verdict on that object after the place (scoring only).
        sim_misplaced: objects out of their goals by the simulator after the cycle, before
            any intervention (scoring only).
        seconds: wall time of the cycle.
    """

    cycle: int
    outcome: str
    cause: str | None
    intervention: str | None
    detail: str
    object: str | None
    sim_in_goal: bool | None
    sim_misplaced: int
    seconds: float

    def row(self) -> dict:
        """The record as a table row."""
        return asdict(self)


def run_cycles(
    collector: Collector,
    seed: int,
    num_cycles: int,
    place_tolerance: float = 0.03,
    open_width: float = 0.06,
    max_pick_failures: int = 2,
    on_result=None,
) -> list[CycleRecord]:
    """``num_cycles`` cycles from one reset (scene seeded ``seed``), interventions as needed.

    Args:
        collector: the cycle's :class:`~robossl_pvp.collection.Collector` on its environment.
        seed: the scene's seed; cycle ``k`` draws from ``episode_seed(seed, k)``.
        num_cycles: cycles to run.
        place_tolerance: farther than this (m) from where the first view saw it, an object
            is out of place (the rack's slots are 9 cm apart).
        open_width: an opened gripper narrower than this (m) holds something.
        max_pick_failures: cycles in a row without a reachable grasp before a person helps.
        on_result: ``on_result(k, EpisodeResult)`` for each cycle (to write the kept demos).
    """
    env, task = collector.env, collector.task
    env.random_state.seed(seed % 2**32)
    env.reset()
    physics = env.physics  # a reset recompiles: the physics of this run
    places = {name: d.top for name, d in collector.view().items()}
    records, pick_failures = [], 0
    for k in range(num_cycles):
        clock = time.perf_counter()
        result = collector.run_cycle(episode_seed(seed, k))
        if on_result is not None:
            on_result(k, result)
        pick_failures = pick_failures + 1 if result.cause in _PICK_FAILURES else 0
        intervention, detail = _check(collector, places, open_width, place_tolerance)
        if intervention is None and pick_failures >= max_pick_failures:
            intervention = "no_graspable_target"
            detail = f"{pick_failures} cycles without a reachable grasp: {result.detail}"
        misplaced = [o.name for o in task.objects if not task.object_in_goal(physics, o.name)]
        if intervention is not None:
            task.put_back(physics, misplaced)
            pick_failures = 0
        outcome = "kept" if result.cause is None else "discarded"
        records.append(
            CycleRecord(
                cycle=k,
                outcome="intervention" if intervention else outcome,
                cause=result.cause,
                intervention=intervention,
                detail=detail or result.detail,
                object=result.attrs.get("object"),
                sim_in_goal=result.attrs.get("sim_in_goal"),
                sim_misplaced=len(misplaced),
                seconds=time.perf_counter() - clock,
            )
        )
    return records


def _check(collector: Collector, places: dict, open_width: float, tolerance: float):
    """``(intervention, detail)`` from the robot's own signals, or ``(None, "")``."""
    task, physics = collector.task, collector.env.physics
    reading = task.tactile(physics)
    width = task.panda.gripper_width(physics)
    if float(reading.forces.max()) > 0.0 or width < open_width:
        return "stuck_in_gripper", (
            f"after letting go the pads feel {reading.forces.max():.1f} N and the gripper "
            f"is {width * 100:.1f} cm open"
        )
    seen = collector.view()
    for name, place in places.items():
        if name not in seen:
            return "object_lost", f"the camera no longer sees {name}"
        shift = float(np.linalg.norm(seen[name].top - place))
        if shift > tolerance:
            return "object_out_of_place", f"the camera sees {name} {shift * 100:.1f} cm away"
    return None, ""
