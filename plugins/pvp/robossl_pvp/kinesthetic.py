"""Scripted "kinesthetic" placing demonstrations: the baseline of Fig 5.8 (section 5.4.3).

In the dissertation a person guided the arm by hand from a held pose into the rack. Those
demonstrations were longer and more variable than PvP's reversed retrievals (41.66 (5.69)
steps against 29.41 (2.22)): a person does not repeat a path or a pace. Here a scripted
teacher stands in for the person, with the variability a person brings:

- **timing**: the number of 5 Hz steps is drawn around ``length_ratio`` times the PvP
  demonstrations' length with the dissertation's coefficient of variation, the share of
  steps spent on the transport and on the insertion varies, and each segment follows a
  minimum-jerk profile warped by a random exponent (some people slow at the start, some
  at the end);
- **path**: the transport to a point above the slot bows sideways by a random amount, the
  point's height above the slot varies, the orientation wobbles in between, and a small
  tremor rides on every interior waypoint; the insertion is straight down the approach
  axis, as a person lines an object up before pushing it in;
- **aim**: the teacher places the object, not the hand: the final pose is the object's
  goal pose composed with the object's pose in the hand as it is held now, so an object
  that turned in the hand is still put in its slot (PvP's reversal replays the retrieval
  instead).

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
from robossl_pvp.collection import (
    CollectionConfig,
    Collector,
    episode_seed,
    place_actions,
    relative_actions,
)
from robossl_pvp.demos import DemoWriter

__all__ = [
    "KinestheticConfig",
    "kinesthetic_length",
    "kinesthetic_poses",
    "record_demo",
    "record_demos",
]


@dataclass(frozen=True)
class KinestheticConfig:
    """The scripted teacher's variability; lengths in metres, angles in degrees.

    Attributes:
        length_ratio: mean kinesthetic length over mean PvP length (41.66 / 29.41).
        length_cv: coefficient of variation of the kinesthetic length (5.69 / 41.66).
        transport_share: range of the share of steps spent reaching the point above the slot.
        via_height: range of that point's height above the goal along the approach axis.
        bow_sigma: std of the transport's sideways bow at its middle.
        warp_range: range of the exponent warping each segment's time (1: minimum jerk).
        wobble_sigma: std of the orientation's wobble at the middle of the path.
        tremor_sigma: std of the tremor added to every interior waypoint.
    """

    length_ratio: float = 41.66 / 29.41
    length_cv: float = 5.69 / 41.66
    transport_share: tuple[float, float] = (0.55, 0.75)
    via_height: tuple[float, float] = (0.05, 0.11)
    bow_sigma: float = 0.03
    warp_range: tuple[float, float] = (0.7, 1.4)
    wobble_sigma: float = 3.0
    tremor_sigma: float = 0.001


def kinesthetic_length(
    pvp_steps: float, rng: np.random.Generator, config: KinestheticConfig
) -> int:
    """Move steps of one demonstration: ``pvp_steps * length_ratio``, spread by ``length_cv``
    (at least 4, so both segments have two steps)."""
    mean = pvp_steps * config.length_ratio
    return max(4, int(round(mean * (1.0 + config.length_cv * rng.normal()))))


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _profile(num: int, rng: np.random.Generator, config: KinestheticConfig) -> np.ndarray:
    """``num + 1`` progress values from 0 to 1: minimum jerk on a randomly warped clock."""
    warp = rng.uniform(*config.warp_range)
    return _min_jerk(np.linspace(0.0, 1.0, num + 1) ** warp)


def kinesthetic_poses(
    start: np.ndarray,
    goal: np.ndarray,
    num_steps: int,
    rng: np.random.Generator,
    config: KinestheticConfig,
) -> list[np.ndarray]:
    """``num_steps + 1`` grip-site poses from ``start`` to exactly ``goal``.

    The transport goes to a point ``via_height`` above ``goal`` along its approach axis (its
    z), bowing sideways; the insertion then moves straight down that axis. The orientation
    turns from ``start``'s to ``goal``'s over the whole path with a wobble that vanishes at
    both ends; tremor is added to the interior positions only.
    """
    if num_steps < 4:
        raise ValueError(f"a kinesthetic demonstration needs at least 4 steps, got {num_steps}")
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    approach = goal[:3, 2]
    via = goal[:3, 3] - rng.uniform(*config.via_height) * approach
    share = rng.uniform(*config.transport_share)
    num_transport = int(np.clip(round(share * num_steps), 2, num_steps - 2))

    chord = via - start[:3, 3]
    side = np.cross(chord, rng.normal(size=3))
    side /= max(np.linalg.norm(side), 1e-12)
    s = _profile(num_transport, rng, config)
    bow = rng.normal(0.0, config.bow_sigma) * np.sin(np.pi * s)
    transport = start[:3, 3] + s[:, None] * chord + bow[:, None] * side
    s = _profile(num_steps - num_transport, rng, config)[1:]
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


def record_demo(
    collector: Collector,
    seed: int,
    pvp_steps: float,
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
    steps = kinesthetic_length(pvp_steps, rng, config)
    poses = kinesthetic_poses(start, goal @ np.linalg.inv(held), steps, rng, config)
    actions = place_actions(relative_actions(poses), num_open)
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
    pvp_steps: float,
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
            cause, obs, actions = record_demo(
                collector, seed_k, pvp_steps, config, collection.num_open
            )
            if cause is None:
                writer.add(obs, actions, attrs={"episode": episode, "seed": seed_k})
                bar.update(1)
            else:
                writer.count_failure(cause)
                bar.set_postfix(writer.failures())
            episode += 1
    return writer
