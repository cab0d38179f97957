"""How the robot's own keep/discard verdict compares with the simulator's, per Fig 5.7 run.

Reads the ``collection_cycles.csv`` of ``pvp.collection`` runs (one row per cycle) and
prints, pooled over settings: cycles, cycles that reached the place, demos kept and how many
of them the simulator says are misplaced, demos rejected on onboard signals and how many of
those the simulator says were placed, the rejections by the signal that decided them, and
the median wall seconds per cycle.

    python plugins/pvp/scripts/onboard_filter.py <run>/collection/collection_cycles.csv ...
"""

from __future__ import annotations

import collections
import csv
import statistics
import sys


def _signal(detail: str) -> str:
    """The onboard signal a rejection names (Collector.onboard_verdict's wording)."""
    for words, signal in (
        ("lost contact", "pad forces"),
        ("the arm ended", "joint encoders"),
        ("on the pads", "contact image"),
        ("the camera", "camera"),
    ):
        if words in detail:
            return signal
    return detail


def summarise(path: str) -> str:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    placed = [r for r in rows if r["sim_in_goal"] in ("True", "False")]
    kept = [r for r in placed if r["outcome"] == "kept"]
    rejected = [r for r in placed if r["cause"] == "place_rejected"]
    signals = collections.Counter(_signal(r["detail"]) for r in rejected)
    seconds = statistics.median(float(r["seconds"]) for r in rows)
    return (
        f"{rows[0]['contact']}: {len(rows)} cycles, {len(placed)} reached the place; "
        f"kept {len(kept)} ({sum(r['sim_in_goal'] == 'False' for r in kept)} misplaced by the "
        f"simulator); rejected {len(rejected)} ({sum(r['sim_in_goal'] == 'True' for r in rejected)}"
        f" placed by the simulator), by signal {dict(signals)}; median {seconds:.1f} s per cycle"
    )


if __name__ == "__main__":
    for path in sys.argv[1:]:
        print(summarise(path))
