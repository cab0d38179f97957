"""A scripted variable-path teacher: the stand-in for kinesthetic teaching in Fig 5.8 (5.4.3).

In the dissertation a person guided the arm by hand from a held pose into the rack. No
person is available here, so Fig 5.8's baseline is a **scripted teacher**, named so wherever
it appears (``dataset.source=kinesthetic`` selects it). It has the kinds of variability a
person brings, each a documented knob of :class:`KinestheticConfig`, and none of them is
set from the dissertation's measured demonstrations (their lengths are a result to compare
with, not a parameter):

- **pace**: a hand speed for the transport and a slower one for the insertion, drawn per
  demonstration; the number of 5 Hz steps follows from the path's length at that pace, so
  lengths vary because paths and paces do. An idle pause before the first move ("remaining
  idle for some time to think", 5.4.3) is drawn too;
- **path**: the transport to a point above the slot bows sideways by a random amount, the
  point's height above the slot varies, the orientation wobbles in between, and a small
  tremor rides on every interior waypoint; the insertion is straight down the approach
  axis, as a person lines an object up before pushing it in. Each segment follows a
  minimum-jerk profile on a randomly warped clock;
- **aim**: the teacher places the object where it sees the slot: the final pose is the
  object's goal, perturbed by an aiming error (a person lines the object up by eye), composed
  with the object's pose in the hand as it is held now;
- **gripper timing**: its own, not PvP's: it holds still at the goal for a drawn number of
  steps, then opens for a drawn number of steps (at least the ``num_open`` the policy's
  evaluator waits for).

What this can and cannot say about human teaching: it tests whether PvP's reversed
retrievals teach a policy better than demonstrations with these variabilities of the same
task; it says nothing about the errors a person makes that this script does not, or how
large a real person's variabilities are.

The poses here are pure geometry (``(4, 4)`` world-frame arrays); the recording through the
simulator is :func:`record_demo`, and a whole set of them :func:`record_demos`, which
``pvp.demos`` runs for ``dataset.source=kinesthetic``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from robossl.errors import ConfigError
from robossl.sim import episode_seed
from robossl_pvp.collection import CollectionConfig, Collector
from robossl_pvp.demos import DemoWriter
from robossl_pvp.reversal import place_actions, relative_actions

__all__ = [
    "KinestheticConfig",
    "kinesthetic_actions",
    "kinesthetic_poses",
    "record_demo",
    "record_demos",
    "segment_steps",
]


@dataclass(frozen=True)
class KinestheticConfig:
    """The scripted teacher's variability; metres, seconds, degrees, 5 Hz steps.

    Attributes:
        hand_speed: range of the transport's mean speed (m/s), drawn per demonstration.
        insertion_speed: range of the insertion's mean speed (m/s), drawn per demonstration.
        pause_steps: range (inclusive) of idle steps before the first move.
        dwell_steps: range (inclusive) of steps held still at the goal before opening.
        extra_open_steps: range (inclusive) of open steps beyond the ``num_open`` release.
        via_height: range of the height of the point above the goal along the approach axis.
        aim_sigma: std per axis of the aiming error's translation (m).
        aim_sigma_deg: std per axis of the aiming error's rotation (deg).
        bow_sigma: std of the transport's sideways bow at its middle.
        warp_range: range of the exponent warping each segment's time (1: minimum jerk).
        wobble_sigma: std of the orientation's wobble at the middle of the path.
        tremor_sigma: std of the tremor added to every interior waypoint.
    """

    hand_speed: tuple[float, float] = (0.06, 0.14)
    insertion_speed: tuple[float, float] = (0.02, 0.05)
    pause_steps: tuple[int, int] = (0, 3)
    dwell_steps: tuple[int, int] = (0, 3)
    extra_open_steps: tuple[int, int] = (0, 2)
    via_height: tuple[float, float] = (0.05, 0.11)
    aim_sigma: float = 0.002
    aim_sigma_deg: float = 1.5
    bow_sigma: float = 0.03
    warp_range: tuple[float, float] = (0.7, 1.4)
    wobble_sigma: float = 3.0
    tremor_sigma: float = 0.001


def segment_steps(distance: float, speed: float, dt: float = 0.2) -> int:
    """5 Hz steps to cover ``distance`` at mean ``speed`` (at least 2)."""
    return max(2, int(np.ceil(distance / (speed * dt))))


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _profile(num: int, rng: np.random.Generator, config: KinestheticConfig) -> np.ndarray:
    """``num + 1`` progress values from 0 to 1: minimum jerk on a randomly warped clock."""
    warp = rng.uniform(*config.warp_range)
    return _min_jerk(np.linspace(0.0, 1.0, num + 1) ** warp)


def kinesthetic_poses(
    start: np.ndarray,
    goal: np.ndarray,
    rng: np.random.Generator,
    config: KinestheticConfig,
    dt: float = 0.2,
) -> list[np.ndarray]:
    """Grip-site poses, one per 5 Hz step, from ``start`` to exactly ``goal``.

    The transport goes to a point ``via_height`` above ``goal`` along its approach axis (its
    z), bowing sideways, at a drawn hand speed; the insertion then moves straight down that
    axis at a drawn insertion speed. The orientation turns from ``start``'s to ``goal``'s
    over the whole path with a wobble that vanishes at both ends; tremor is added to the
    interior positions only.
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    approach = goal[:3, 2]
    height = rng.uniform(*config.via_height)
    via = goal[:3, 3] - height * approach
    chord = via - start[:3, 3]
    num_transport = segment_steps(float(np.linalg.norm(chord)), rng.uniform(*config.hand_speed), dt)
    num_insertion = segment_steps(height, rng.uniform(*config.insertion_speed), dt)
    num_steps = num_transport + num_insertion

    side = np.cross(chord, rng.normal(size=3))
    side /= max(np.linalg.norm(side), 1e-12)
    s = _profile(num_transport, rng, config)
    bow = rng.normal(0.0, config.bow_sigma) * np.sin(np.pi * s)
    transport = start[:3, 3] + s[:, None] * chord + bow[:, None] * side
    s = _profile(num_insertion, rng, config)[1:]
    insertion = via + s[:, None] * (goal[:3, 3] - via)
    positions = np.vstack([transport, insertion])
    positions[1:-1] += rng.normal(0.0, config.tremor_sigma, (num_steps - 1, 3))

    progress = np.linspace(0.0, 1.0, num_steps + 1)
    ends = Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]]))
    turn = Slerp([0.0, 1.0], ends)(progress)
    wobble = np.radians(rng.normal(0.0, config.wobble_sigma, 3)) * np.sin(np.pi * progress)[:, None]
    rotations = (Rotation.from_rotvec(wobble) * turn).as_matrix()

    poses = []
    for position, rotation in zip(positions, rotations, strict=True):
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rotation, position
        poses.append(pose)
    poses[0], poses[-1] = start.copy(), goal.copy()
    return poses


def kinesthetic_actions(
    poses: list[np.ndarray], rng: np.random.Generator, config: KinestheticConfig, num_open: int
) -> np.ndarray:
    """The teacher's ``(T, 7)`` actions along ``poses``: an idle pause, the moves with the
    gripper closed, a dwell at the goal, then at least ``num_open`` open steps."""
    pause = rng.integers(config.pause_steps[0], config.pause_steps[1] + 1)
    dwell = rng.integers(config.dwell_steps[0], config.dwell_steps[1] + 1)
    extra = rng.integers(config.extra_open_steps[0], config.extra_open_steps[1] + 1)
    still = np.zeros((1, 6))
    moves = np.vstack(
        [np.repeat(still, pause, 0), relative_actions(poses), np.repeat(still, dwell, 0)]
    )
    return place_actions(moves, num_open + int(extra))


def _aim_error(rng: np.random.Generator, config: KinestheticConfig) -> np.ndarray:
    """The teacher's error lining the object up by eye, as a relative pose."""
    error = np.eye(4)
    error[:3, :3] = Rotation.from_rotvec(
        np.radians(rng.normal(0.0, config.aim_sigma_deg, 3))
    ).as_matrix()
    error[:3, 3] = rng.normal(0.0, config.aim_sigma, 3)
    return error


def record_demo(
    collector: Collector,
    seed: int,
    config: KinestheticConfig,
    num_open: int = 5,
):
    """One kinesthetic demonstration from the PvP pick of ``seed`` (the placing start state).

    Returns ``(cause, obs, actions)``: ``cause`` None with the wrist frames ``(T, S, S, 3)``
    and eq 5.5's actions ``(T, 7)`` when the object ended in its goal, else the pick's cause
    or ``"misplaced"`` (a person would have redone the demonstration) and empty data.
    """
    picked = collector.pick(seed)
    if picked.cause is not None:
        return picked.cause, {}, None
    env, task, physics = collector.env, collector.task, collector.env.physics
    rng = np.random.default_rng([seed, 1])
    start = task.ee_pose(physics)
    held = np.linalg.inv(start) @ task.object_pose(physics, picked.target)
    goal = next(o.goal_pose for o in task.objects if o.name == picked.target)
    seen = goal @ _aim_error(rng, config)
    poses = kinesthetic_poses(start, seen @ np.linalg.inv(held), rng, config)
    actions = kinesthetic_actions(poses, rng, config, num_open)
    frames = [collector.wrist_frame()]
    for action in actions[:-1]:
        frames.append(env.step(action).observation["wrist_rgb"])
    env.step(actions[-1])
    if not task.object_in_goal(physics, picked.target):
        return "misplaced", {}, None
    return None, {"wrist_rgb": np.stack(frames)}, actions


def record_demos(
    factory: Callable[[], Any],
    path: str | Path,
    num_demos: int,
    collection: CollectionConfig,
    seed: int,
    config: KinestheticConfig,
    env_args: dict[str, Any],
    max_attempts: int,
    valid_fraction: float,
) -> DemoWriter:
    """Record kinesthetic demonstrations into ``path`` until it holds ``num_demos``.

    Episode ``k`` starts from the PvP pick of ``episode_seed(seed + 1, k)`` (its own seeds,
    apart from the PvP collection's); only placed demonstrations are kept, as a person would
    redo one, and the others are counted by cause. A file left by a stopped run is continued
    at the next episode.

    Raises:
        ConfigError: ``max_attempts`` episodes ran without enough placed demonstrations.
    """
    from tqdm.auto import tqdm

    writer = DemoWriter(path, env_args, valid_fraction)
    if writer.num_demos >= num_demos:
        return writer
    collector = Collector(factory(), collection)
    episode = writer.num_demos + sum(writer.failures().values())
    bar = tqdm(total=num_demos, initial=writer.num_demos, desc="kinesthetic demos", unit="demo")
    with bar:
        while writer.num_demos < num_demos:
            if episode >= max_attempts:
                raise ConfigError(
                    f"kinesthetic demonstrations: {writer.num_demos} of {num_demos} in "
                    f"{episode} episodes (failures {writer.failures()}); kept in {path}; raise "
                    "dataset.max_attempts to go on"
                )
            seed_k = episode_seed(seed + 1, episode)
            cause, obs, actions = record_demo(collector, seed_k, config, collection.num_open)
            if cause is None:
                writer.add(obs, actions, attrs={"episode": episode, "seed": seed_k})
                bar.update(1)
            else:
                writer.count_failure(cause)
                bar.set_postfix(writer.failures())
            episode += 1
    return writer
