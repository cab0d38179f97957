"""Rollout collection frames/s vs the raw MuJoCo render rate, measured in the same run.

For each simulator: (1) the raw rate of ``physics.render`` of a 64x64 frame from the same
camera, in this process, with only a physics step between frames; (2) collection with the
dataset's code in this process (physics, policy, grayscale conversion, stacking); (3) the
same with worker processes (wall clock including the workers' start-up). Collection cannot
beat (1) per process, so (2)/(1) is the overhead and (3)/(1) the parallel gain (bounded by
the free cores).

    MUJOCO_GL=egl .venv/bin/python plugins/ssm/benchmarks/rollout.py [--episodes 8] [--length 16]
"""

from __future__ import annotations

import argparse
import functools
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # a script, not a library: set before mujoco loads

from robossl_ssm.simulators.pendulum import make_pendulum  # noqa: E402
from robossl_ssm.simulators.pushing import make_pushing  # noqa: E402
from robossl_ssm.simulators.reacher import make_reacher  # noqa: E402
from robossl_ssm.simulators.rollouts import collect_rollouts  # noqa: E402

SIMULATORS = {
    "pendulum": (make_pendulum, "side", 0.0),
    "reacher": (make_reacher, "fixed", 0.0),
    "pushing": (make_pushing, "top", [0.5, 0.0]),
}


def raw_render_rate(make, camera: str, frames: int) -> float:
    """Frames/s of bare ``physics.render`` calls, one physics step between frames.

    The step (microseconds) keeps the scene changing: re-rendering an unchanged scene reads
    faster on Mesa than any real rollout frame can.
    """
    env = make(random_state=0)
    env.reset()
    env.physics.render(64, 64, camera_id=camera)
    start = time.perf_counter()
    for _ in range(frames):
        env.physics.step()
        env.physics.render(64, 64, camera_id=camera)
    rate = frames / (time.perf_counter() - start)
    env.close()
    return rate


def collection_rate(make, episodes: int, length: int, workers: int, mean) -> float:
    """Frames/s of :func:`collect_rollouts` (wall clock, start-up included)."""
    start = time.perf_counter()
    collect_rollouts(
        functools.partial(make),
        episodes,
        length,
        seed=0,
        action_mean=mean,
        num_workers=workers,
        progress=False,
    )
    return episodes * length / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--length", type=int, default=16)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", choices=sorted(SIMULATORS), nargs="*")
    args = parser.parse_args()
    frames = args.episodes * args.length
    print(
        f"MUJOCO_GL={os.environ['MUJOCO_GL']}, {os.cpu_count()} CPUs, 64x64 gray, "
        f"{args.episodes} episodes x {args.length} frames"
    )
    cols = (
        "simulator",
        "raw render f/s",
        "collect 1 proc f/s",
        f"collect {args.workers} workers f/s",
    )
    print(f"{cols[0]:<12}{cols[1]:>16}{cols[2]:>20}{cols[3]:>24}")
    for name in args.only or SIMULATORS:
        make, camera, mean = SIMULATORS[name]
        raw = raw_render_rate(make, camera, frames)
        single = collection_rate(make, args.episodes, args.length, 0, mean)
        multi = collection_rate(make, args.episodes, args.length, args.workers, mean)
        print(
            f"{name:<12}{raw:>16.1f}{single:>13.1f} ({single / raw:4.0%}){multi:>17.1f} "
            f"({multi / raw:4.0%})"
        )


if __name__ == "__main__":
    main()
