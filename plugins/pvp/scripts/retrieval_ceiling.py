"""How often reversing the retrieval can place at all, and why it cannot: per retrieval shape.

A placing policy that imitates PvP can at best undo the retrieval that brought the object
to its start. Where the object moved in the hand on the way, undoing the hand's motion
leaves it off its goal. For each pick of a placing run (its ``placing.csv`` seeds, so the
very starts its policy was scored on), this picks again under each retrieval shape and

- plays the reversal oracle (``pvp.reversal_oracle``: the pick's own noise-free reversed
  retrieval) and scores it with the task's test;
- before that, predicts where the reversal would leave the object from the in-hand pose
  alone: the object's pose in the hand now, carried to the pose the hand grasped at (the
  expert's moves composed). Its distance to the goal is the in-hand shift, in cm and deg.

    .venv/bin/python plugins/pvp/scripts/retrieval_ceiling.py <run>/pvp.placing/placing.csv \
        [--image-size 64] [--variants default fixed_grasp_orientation fast slow]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
from pathlib import Path

import numpy as np

from robossl_pvp.baselines import ReversalOracle
from robossl_pvp.collection import CollectionConfig, Collector
from robossl_pvp.evaluators.placing import Placing
from robossl_pvp.noise import command_to_pose
from robossl_pvp.retrieval import RetrievalConfig
from robossl_pvp.tasks import make_dish_rack

#: Retrieval shapes compared (robossl_pvp/retrieval.py); "default" is the one collection uses.
VARIANTS = {
    "default": RetrievalConfig(),
    "fixed_grasp_orientation": RetrievalConfig(fixed_orientation=False),
    "fast": RetrievalConfig(speed=0.3),
    "slow": RetrievalConfig(speed=0.08),
}


def in_hand_shift(task, physics, target: str, expert: np.ndarray) -> tuple[float, float]:
    """Where the reversal would leave the object if the hand retraced exactly: cm and deg of
    its symmetry axis from the goal."""
    hand = task.ee_pose(physics)
    grasped_at = hand.copy()
    for action in expert[expert[:, 6] >= 0.5]:
        grasped_at = grasped_at @ command_to_pose(action[:6])
    predicted = grasped_at @ np.linalg.inv(hand) @ task.object_pose(physics, target)
    goal = next(o.goal_pose for o in task.objects if o.name == target)
    distance = 100 * float(np.linalg.norm(predicted[:3, 3] - goal[:3, 3]))
    cosine = np.clip(predicted[:3, 2] @ goal[:3, 2], -1.0, 1.0)
    return distance, float(np.degrees(np.arccos(cosine)))


def measure(seeds: list[int], retrieval: RetrievalConfig, image_size: int) -> list[dict]:
    """One row per seed: the pick's outcome, the predicted in-hand shift, the oracle's."""
    env = make_dish_rack(image_size=image_size)
    collector = Collector(env, CollectionConfig(retrieval=retrieval))
    placing, rows = Placing(max_steps=60), []
    try:
        for seed in seeds:
            picked = collector.pick(seed)
            if picked.cause is not None:
                rows.append({"seed": seed, "pick": picked.cause})
                continue
            shift_cm, shift_deg = in_hand_shift(
                collector.task, env.physics, picked.target, picked.expert
            )
            row, _ = placing._rollout(ReversalOracle(), collector, picked)
            rows.append(
                {
                    "seed": seed,
                    "pick": "ok",
                    "placed": bool(row["success"]),
                    "shift_cm": shift_cm,
                    "shift_deg": shift_deg,
                    "error_cm": row["error_cm"],
                }
            )
    finally:
        env.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("placing_csv", type=Path)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    with args.placing_csv.open() as f:
        seeds = [int(row["seed"]) for row in csv.DictReader(f)]
    print(f"{len(seeds)} picks from {args.placing_csv}")
    print("| retrieval | picked | oracle placed | in-hand shift cm, median (max) | deg (max) |")
    print("| --- | --- | --- | --- | --- |")
    for name in args.variants:
        rows = measure(seeds, VARIANTS[name], args.image_size)
        ok = [r for r in rows if r["pick"] == "ok"]
        placed = sum(r["placed"] for r in ok)
        cm = np.array([r["shift_cm"] for r in ok])
        deg = np.array([r["shift_deg"] for r in ok])
        print(
            f"| {name} ({dataclasses.asdict(VARIANTS[name])}) | {len(ok)}/{len(rows)} | "
            f"{placed}/{len(ok)} | {np.median(cm):.2f} ({cm.max():.2f}) | "
            f"{np.median(deg):.1f} ({deg.max():.1f}) |",
            flush=True,
        )
        failed = [r for r in ok if not r["placed"]]
        for r in failed:
            print(
                f"    not placed: seed {r['seed']}, shift {r['shift_cm']:.2f} cm / "
                f"{r['shift_deg']:.1f} deg, final error {r['error_cm']:.2f} cm"
            )


if __name__ == "__main__":
    main()
