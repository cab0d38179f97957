"""The PvP collection cycle (section 5.3.1): grasp, retrieve, reverse, roll out; eqs 5.1-5.5.

One call of :func:`collect_episode` is one cycle on a task whose objects stand in their
goals: view the scene, plan grasps on the language target, pick one at random, approach
through a pregrasp pose, close the gripper under compliant control (CCG), check the contact
area and regrasp deeper when it is small (TR), retrieve under rotational compliance through
the pregrasp to a clearance pose sampled around a fixed pose, recording the end-effector
pose at 120 Hz (eq 5.1). The dense retrieval is resampled at the policy's 5 Hz by nearest
time (5.2), reversed (5.3) and turned into relative actions (5.4); the robot then plays
those actions from the clearance pose back into the goal through ``env.step``, recording the
wrist frames, and opens the gripper for N steps (5.5). Every failure is detected on the
simulator state and returned as its cause; the caller discards the episode and goes on.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch

from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec, episode_seed, map_episodes
from robossl_pvp.control import COMPLIANT, STIFF
from robossl_pvp.demos import DemoWriter
from robossl_pvp.grasping import AntipodalPlanner, Grasp, GraspPlanner, with_pose_error
from robossl_pvp.motion import IKFailed, JointPlanner, MotionFailure
from robossl_pvp.noise import NoiseConfig, place_commands, pose_to_command
from robossl_pvp.retrieval import RetrievalConfig, nearer_turn, retrieval_legs
from robossl_robots import robots
from robossl_robots.calibration import Calibration, calibrate
from robossl_robots.reach import reachable_configuration

__all__ = [
    "CAUSES",
    "CollectionConfig",
    "Collector",
    "EpisodeResult",
    "PickResult",
    "collect_demos",
    "place_actions",
    "relative_actions",
    "resample_nearest",
]


# -- eqs 5.2-5.5: from the dense retrieval to place actions ---------------------------------
def resample_nearest(times: Sequence[float], poses: Sequence[np.ndarray], dt: float) -> list:
    """Eq 5.2: ``M̄ + 1`` poses ``dt`` apart, each the dense pose nearest in time.

    ``M̄ = ceil((t_M - t_0) / dt)``; sample ``k`` is the pose whose time is nearest to
    ``t_0 + k dt`` (the earlier one on a tie), so the last sample is ``T_M``.
    """
    times = np.asarray(times, float)
    if len(times) != len(poses) or len(times) == 0:
        raise ValueError(f"{len(times)} times for {len(poses)} poses")
    if np.any(np.diff(times) < 0):
        raise ValueError("retrieval times must not decrease")
    steps = math.ceil((times[-1] - times[0]) / dt - 1e-9)
    grid = times[0] + dt * np.arange(steps + 1)
    after = np.minimum(np.searchsorted(times, grid), len(times) - 1)
    before = np.maximum(after - 1, 0)
    nearest = np.where(grid - times[before] <= np.abs(times[after] - grid), before, after)
    return [np.asarray(poses[i], float) for i in nearest]


def relative_actions(place_poses: Sequence[np.ndarray]) -> np.ndarray:
    """Eq 5.4: ``(M̄, 6)`` relative moves ``T̄_{M̄-i}^{-1} T̄_{M̄-i-1}`` along the place poses.

    ``place_poses`` is the reversed resampled retrieval (eq 5.3), clearance pose first; each
    row is the translation (in the current end-effector frame) and rotation vector.
    """
    pairs = zip(place_poses[:-1], place_poses[1:], strict=True)
    return np.array([pose_to_command(np.linalg.inv(a) @ b) for a, b in pairs]).reshape(-1, 6)


def place_actions(moves: np.ndarray, num_open: int = 5) -> np.ndarray:
    """Eq 5.5's actions: each move with the gripper closed (1), then ``num_open`` steps that
    hold the pose (identity move) and open the gripper (0); ``(M̄ + N, 7)`` float32."""
    closed = np.hstack([moves, np.ones((len(moves), 1))])
    release = np.zeros((num_open, 7))
    return np.vstack([closed, release]).astype(np.float32)


# -- the cycle --------------------------------------------------------------------------------
CAUSES = ("no_grasp", "ik_failed", "planning_failed", "unstable_grasp", "dropped", "misplaced")
"""Why an episode is discarded, in the order the cycle can meet them."""


@dataclass(frozen=True)
class CollectionConfig:
    """The options of one PvP cycle (section 5.3.1); times in seconds, lengths in metres.

    Attributes:
        target: the language target of the grasp planner ("plates", "blue plate", ...).
        ccg: close the gripper under minimal stiffness (compliant control for grasping).
        tactile_regrasp: check the contact area after closing and regrasp deeper when it
            covers less than ``min_coverage`` of the pad, up to ``regrasp_budget`` times.
        noise: noise-augmented collection (section 5.3.2) with ``noise_config``.
        record_hz: the retrieval log's rate (eq 5.1; the Panda's 120 Hz encoder log).
        policy_hz: the place rollout's rate (eq 5.2's 1 / Δt).
        num_open: N, the open-gripper steps ending a demonstration (eq 5.5).
        pregrasp_offset: the pregrasp pose's offset from the grasp, against the approach.
        clearance: the fixed position the clearance pose is sampled around, world frame.
        clearance_sigma: σ_tr of the clearance pose's translation noise (2.5 cm).
        retrieval: the retrieval's pace, compliance and clearance orientation
            (:mod:`robossl_pvp.retrieval`).
        max_grasp_tries: grasps tried (in random order) for a reachable one.
        dropped_distance: the object moved this far in the gripper frame, or a pad lost
            contact: it fell. Smaller slips and pivots are left to the final check (an
            object that turned in the hand ends up misplaced).
        grasp_noise_t, grasp_noise_deg: the perception error of the planned grasp poses,
            std per axis in metres and degrees (:func:`~robossl_pvp.grasping.with_pose_error`;
            0: the exact grasps of the mesh sampler). Drawn from the episode seed's own
            stream, so it changes no other draw of the episode.
    """

    target: str = "plates"
    ccg: bool = True
    tactile_regrasp: bool = True
    noise: bool = False
    noise_config: NoiseConfig = NoiseConfig()
    record_hz: float = 120.0
    policy_hz: float = 5.0
    num_open: int = 5
    pregrasp_offset: float = 0.08
    clearance: tuple[float, float, float] = (-0.05, 0.0, 0.42)
    clearance_sigma: float = 0.025
    approach_time: float = 0.8
    close_time: float = 0.6
    retrieval: RetrievalConfig = RetrievalConfig()
    transfer_speed: float = 1.0
    min_coverage: float = 0.35
    regrasp_budget: int = 2
    max_regrasp_shift: float = 0.02
    max_grasp_tries: int = 6
    dropped_distance: float = 0.05
    grasp_noise_t: float = 0.0
    grasp_noise_deg: float = 0.0

    def __post_init__(self):
        for name in ("grasp_noise_t", "grasp_noise_deg"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f"CollectionConfig.{name} must be finite and >= 0, got {value}")


#: The stream of an episode seed that the grasp-pose error is drawn from (the episode's
#: own generator is ``default_rng(seed)``; the kinesthetic baseline uses stream 1).
_GRASP_ERROR_STREAM = 2


@dataclass(frozen=True)
class PickResult:
    """A pick (:meth:`Collector.pick`): ``cause`` None and ``target`` held at the clearance
    pose, or the cause it failed for (one of :data:`CAUSES` before ``misplaced``).
    ``expert`` holds the noise-free place actions PvP would record from this pick
    (eqs 5.2-5.5), what a placing evaluator compares a policy's actions with."""

    cause: str | None
    target: str | None = None
    detail: str = ""
    expert: np.ndarray | None = None


@dataclass
class EpisodeResult:
    """One cycle: ``cause`` None and the demonstration, or the cause it was discarded for.

    ``tactile`` holds the readings before and after each regrasp (Fig 5.4);
    ``timings`` the wall seconds of each phase.
    """

    cause: str | None
    obs: dict[str, np.ndarray] = field(default_factory=dict)
    actions: np.ndarray | None = None
    attrs: dict[str, Any] = field(default_factory=dict)
    tactile: list[Any] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    detail: str = ""


class Collector:
    """Runs PvP cycles on one environment (a worker holds one).

    Args:
        env: a ``composer.Environment`` of a PvP task (``make_dish_rack(...)``).
        config: the cycle's options.
        planner: the grasp planner (default: :class:`~robossl_pvp.grasping.AntipodalPlanner`).
    """

    def __init__(
        self, env, config: CollectionConfig | None = None, planner: GraspPlanner | None = None
    ):
        self.env, self.config = env, config or CollectionConfig()
        self.planner = planner or AntipodalPlanner()
        self.robot = robots.get("panda")
        self._calibration: Calibration | None = None

    @property
    def task(self):
        """The environment's task (the one door to the physics)."""
        return self.env.task

    def calibration(self) -> Calibration:
        """DH-Panda-to-simulator transforms, measured once per environment (its base is fixed)."""
        if self._calibration is None:
            generator = torch.Generator().manual_seed(0)
            configurations = self.robot.sample(6, generator).numpy()
            self._calibration = calibrate(self._grip_pose_at, self.robot, configurations)
        return self._calibration

    def _grip_pose_at(self, q: np.ndarray) -> np.ndarray:
        """The simulator's grip-site pose at arm angles ``q``, state restored afterwards."""
        physics, task = self.env.physics, self.task
        model, data = physics.model.ptr, physics.data.ptr
        saved = data.qpos.copy()
        data.qpos[task.panda.qpos_index] = q
        mujoco.mj_kinematics(model, data)
        pose = task.ee_pose(physics)
        data.qpos[:] = saved
        mujoco.mj_forward(model, data)
        return pose

    def collect_episode(self, seed: int) -> EpisodeResult:
        """Reset the task with ``seed`` and run one cycle; never raises for a failed cycle."""
        rng = np.random.default_rng(seed)
        self.env.random_state.seed(seed % 2**32)
        self.env.reset()
        timings: dict[str, float] = {}
        try:
            result = self._cycle(rng, seed, timings)
        except MotionFailure as failure:
            result = EpisodeResult(failure.cause, detail=str(failure))
        result.timings = timings
        result.attrs.setdefault("seed", int(seed))
        return result

    def pick(self, seed: int) -> PickResult:
        """Reset the task with ``seed``, grasp and retrieve to the clearance pose, and stop.

        This is the start state of a placing rollout (section 5.4.2): the object held above
        the scene, away from its goal. The environment is left in that state; never raises
        for a failed pick (the cause says why).
        """
        rng = np.random.default_rng(seed)
        self.env.random_state.seed(seed % 2**32)
        self.env.reset()
        try:
            picked = self._pick(rng, seed, {})
        except MotionFailure as failure:
            return PickResult(failure.cause, detail=str(failure))
        if isinstance(picked, EpisodeResult):
            return PickResult(picked.cause, picked.attrs.get("target"), detail=picked.detail)
        return PickResult(None, picked[0], expert=self.expert_actions(picked[2]))

    # -- phases --------------------------------------------------------------------------
    def _pick(self, rng: np.random.Generator, seed: int, timings: dict[str, float]):
        """Plan, reach, grasp and retrieve: ``(target, readings, retrieval log, attrs)``, or
        the failed episode's :class:`EpisodeResult`."""
        cfg, task, physics = self.config, self.task, self.env.physics
        clock = time.perf_counter()
        grasps = self.planner.plan(task, physics, cfg.target, rng)
        errors = np.random.default_rng([int(seed), _GRASP_ERROR_STREAM])
        grasps = with_pose_error(grasps, cfg.grasp_noise_t, cfg.grasp_noise_deg, errors)
        timings["grasp_planning"] = time.perf_counter() - clock
        if not grasps:
            return EpisodeResult("no_grasp", detail=f"no antipodal grasp on {cfg.target!r}")
        clock = time.perf_counter()
        grasp, q_pregrasp = self._reachable_grasp(grasps, rng)
        timings["ik"] = time.perf_counter() - clock
        clock = time.perf_counter()
        self._transfer(q_pregrasp)
        timings["transfer"] = time.perf_counter() - clock
        clock = time.perf_counter()
        grasp_pose, readings, stable = self._grasp(grasp)
        timings["grasp"] = time.perf_counter() - clock
        attrs = {"target": grasp.target, "grasp_depth": grasp.depth, "regrasps": len(readings) - 1}
        if not stable:
            return EpisodeResult(
                "unstable_grasp",
                attrs=attrs,
                tactile=readings,
                detail="contact area below threshold after the regrasp budget",
            )
        clock = time.perf_counter()
        retrieval, dropped = self._retrieve(grasp.target, rng)
        timings["retrieve"] = time.perf_counter() - clock
        if dropped:
            return EpisodeResult(
                "dropped",
                attrs=attrs,
                tactile=readings,
                detail=f"{grasp.target} slipped during the retrieval",
            )
        return grasp.target, readings, retrieval, attrs

    def _cycle(self, rng: np.random.Generator, seed: int, timings: dict) -> EpisodeResult:
        cfg, task, physics = self.config, self.task, self.env.physics
        picked = self._pick(rng, seed, timings)
        if isinstance(picked, EpisodeResult):
            return picked
        target, readings, retrieval, attrs = picked
        clock = time.perf_counter()
        obs, actions = self._place(retrieval, rng)
        timings["place"] = time.perf_counter() - clock
        attrs["num_place_steps"] = len(actions) - cfg.num_open
        if not task.object_in_goal(physics, target):
            return EpisodeResult(
                "misplaced",
                attrs=attrs,
                tactile=readings,
                detail=f"{target} is not back in its goal",
            )
        return EpisodeResult(None, obs, actions, attrs, readings)

    def _reachable_grasp(self, grasps, rng):
        """A grasp chosen at random whose pregrasp and grasp poses IK reaches collision-free;
        the jaws are symmetric, so each grasp is also tried turned half a turn."""
        task, physics, cfg = self.task, self.env.physics, self.config
        calibration, q_now = self.calibration(), task.arm_qpos(physics)

        def collides(q):
            return task.panda.in_collision(physics, q)

        tried = [grasps[i] for i in rng.permutation(len(grasps))[: cfg.max_grasp_tries]]
        last: MotionFailure | None = None
        for grasp in tried:
            turns = (np.eye(4), _HALF_TURN)
            if nearer_turn(grasp.pose, grasp.pose @ _HALF_TURN):
                turns = turns[::-1]
            for turn in turns:
                pose = grasp.pose @ turn
                pregrasp = pose @ _offset(-cfg.pregrasp_offset)
                try:
                    q_pre = self._configuration(calibration, pregrasp, q_now, collides)
                    self._configuration(calibration, pose, q_pre, collides)
                except IKFailed as failure:
                    last = failure
                    continue
                return replace(grasp, pose=pose), q_pre
        raise last

    def _configuration(
        self, calibration: Calibration, pose: np.ndarray, near: np.ndarray, collides
    ) -> np.ndarray:
        """The collision-free configuration reaching grip-site ``pose`` nearest ``near``.

        Raises:
            IKFailed: none of the 16 IK solutions reaches it within 1 mm / 0.01 rad inside the
                joint limits and free of collisions (a failure cause of the episode).
        """
        reach = reachable_configuration(self.robot, calibration, pose, near, collides)
        if not reach.reached:
            raise IKFailed(
                f"no collision-free IK solution reaches the grip-site pose at "
                f"{np.round(pose[:3, 3], 3).tolist()} ({reach.num_reaching} of "
                f"{reach.num_solutions} IK solutions within tolerance, all in collision or "
                "none reaching it)"
            )
        return reach.q

    def _transfer(self, q_goal: np.ndarray) -> None:
        """RRTConnect from the current configuration, tracked waypoint by waypoint."""
        task, physics, cfg = self.task, self.env.physics, self.config
        planner = JointPlanner(
            self.robot.lower.numpy(),
            self.robot.upper.numpy(),
            lambda q: task.panda.in_collision(physics, q),
        )
        path = planner.plan(task.arm_qpos(physics), q_goal)
        fk = self.robot.fk(torch.as_tensor(path)).numpy()
        poses = self.calibration().world_pose(fk)
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        for pose, step in zip(poses[1:], steps, strict=True):
            task.servo(physics, pose, gripper=0.0, duration=max(step / cfg.transfer_speed, 0.02))
        task.servo(physics, poses[-1], gripper=0.0, duration=0.1, hold=0.3)

    def _grasp(self, grasp: Grasp):
        """Approach, close (CCG when enabled), and with TR regrasp deeper while the contact
        area is small. Returns the grasp pose used, the tactile readings, stability."""
        task, physics, cfg = self.task, self.env.physics, self.config
        closing = COMPLIANT if cfg.ccg else STIFF
        pose, readings = grasp.pose, []
        for attempt in range(cfg.regrasp_budget + 1):
            task.servo(physics, pose, gripper=0.0, duration=cfg.approach_time, hold=0.2)
            task.servo(physics, pose, gripper=1.0, stiffness=closing, duration=cfg.close_time)
            reading = task.tactile(physics)
            readings.append(reading)
            if not cfg.tactile_regrasp or reading.coverage >= cfg.min_coverage:
                return pose, readings, True
            if attempt == cfg.regrasp_budget:
                break
            task.servo(physics, pose, gripper=0.0, stiffness=closing, duration=cfg.close_time)
            pose = pose @ _offset(self._depth_correction(reading))
        return pose, readings, False

    def _depth_correction(self, reading) -> float:
        """How much deeper to grasp: the contact centroid's offset towards the fingertip
        (``z > 0`` in the pad frame) is how far the object sits short of the pad's centre;
        without any contact, a pad's half length."""
        offsets = reading.centroids[:, 1]
        shift = float(np.nanmax(offsets)) if np.isfinite(offsets).any() else 0.01
        return float(np.clip(shift, 0.004, self.config.max_regrasp_shift))

    def _retrieve(self, target: str, rng: np.random.Generator):
        """Through the pregrasp to a sampled clearance pose (:func:`retrieval_legs`: wrist
        compliant on the first leg only, fixed clearance orientation), logging the grip site
        at ``record_hz`` (eq 5.1). Returns the log and whether the object moved in the hand
        (slipped or fell)."""
        task, physics, cfg = self.task, self.env.physics, self.config
        start = task.ee_pose(physics)
        held = np.linalg.inv(start) @ task.object_pose(physics, target)
        position = np.asarray(cfg.clearance) + rng.normal(0.0, cfg.clearance_sigma, 3)
        log = []
        for leg in retrieval_legs(start, cfg.pregrasp_offset, position, cfg.retrieval):
            samples = task.servo(
                physics,
                leg.goal,
                gripper=1.0,
                stiffness=leg.stiffness,
                duration=leg.duration,
                record_hz=cfg.record_hz,
            )
            offset = log[-1][0] if log else 0.0
            log += [(offset + t, p) for t, p in samples[1 if log else 0 :]]
        now = np.linalg.inv(task.ee_pose(physics)) @ task.object_pose(physics, target)
        moved = float(np.linalg.norm(now[:3, 3] - held[:3, 3]))
        lost = float(task.tactile(physics).forces.min()) <= 0.0
        return log, lost or moved > cfg.dropped_distance

    def expert_actions(self, retrieval) -> np.ndarray:
        """Eqs 5.2-5.5 without noise: the place actions reversing ``retrieval``."""
        times, poses = zip(*retrieval, strict=True)
        place = resample_nearest(times, poses, 1.0 / self.config.policy_hz)[::-1]
        return place_actions(relative_actions(place), self.config.num_open)

    def _place(self, retrieval, rng: np.random.Generator):
        """Eqs 5.2-5.5: resample, reverse, relative actions, roll out through ``env.step``."""
        cfg = self.config
        times, poses = zip(*retrieval, strict=True)
        place = resample_nearest(times, poses, 1.0 / cfg.policy_hz)[::-1]
        noise = cfg.noise_config if cfg.noise else None
        executed, recorded = place_commands(place, rng if noise else None, noise)
        labels = place_actions(recorded, cfg.num_open)
        commands = place_actions(executed, cfg.num_open)
        frames = [self.wrist_frame()]
        for command in commands[:-1]:
            frames.append(self.env.step(command).observation["wrist_rgb"])
        self.env.step(commands[-1])
        return {"wrist_rgb": np.stack(frames)}, labels

    def wrist_frame(self) -> np.ndarray:
        """The wrist camera now (the last environment step's frame predates the servoing)."""
        camera = self.task.observables["wrist_rgb"]
        return np.asarray(camera.observation_callable(self.env.physics)())


_HALF_TURN = np.diag([-1.0, -1.0, 1.0, 1.0])


def _offset(distance: float) -> np.ndarray:
    """A move of ``distance`` along the grip site's approach axis (its z)."""
    out = np.eye(4)
    out[2, 3] = distance
    return out


# -- many episodes: the core's worker pool, one writer -------------------------------------
def _run_episode(collector: Collector, item: tuple[int, int]) -> tuple[int, EpisodeResult]:
    seed, episode = item
    return episode, collector.collect_episode(episode_seed(seed, episode))


def _results(
    simulator: SimulatorSpec, config: CollectionConfig, seed: int, start: int, num_workers: int
) -> Iterator[tuple[int, EpisodeResult]]:
    """Episodes ``start, start+1, ...`` in order, from ``num_workers`` processes (0: here)."""
    episodes = ((seed, k) for k in range(start, 2**62))
    init = functools.partial(Collector, config=config)
    return map_episodes(simulator, init, _run_episode, episodes, num_workers)


def collect_demos(
    simulator: SimulatorSpec,
    path: str | Path,
    num_demos: int,
    config: CollectionConfig,
    seed: int,
    env_args: dict[str, Any],
    max_attempts: int,
    num_workers: int = 2,
    valid_fraction: float = 0.1,
    progress: bool = True,
) -> DemoWriter:
    """Collect successful episodes into ``path`` until it holds ``num_demos``.

    Workers each hold one environment and a :class:`Collector`; this process alone writes
    the file, in episode order (``imap``), so the committed and failed episodes are always
    a prefix of the episode numbers. The file is continued where a previous (killed) run
    left it: numbering resumes after the committed and the counted-as-failed episodes.

    Raises:
        ConfigError: ``max_attempts`` episodes ran (over all runs) without enough successes;
            the message gives the failures by cause, and the file keeps what was collected.
    """
    from tqdm.auto import tqdm

    writer = DemoWriter(path, env_args, valid_fraction)
    failures = writer.failures()
    start = writer.num_demos + sum(failures.values())
    if writer.num_demos >= num_demos:
        return writer
    bar = tqdm(
        total=num_demos,
        initial=writer.num_demos,
        desc="pvp demos",
        unit="episode",
        disable=not progress,
    )
    with bar:
        bar.set_postfix(failures or {"failures": 0})
        for episode, result in _results(simulator, config, seed, start, num_workers):
            if result.cause is None:
                writer.add(result.obs, result.actions, attrs={**result.attrs, "episode": episode})
                bar.update(1)
            else:
                writer.count_failure(result.cause)
                failures[result.cause] = failures.get(result.cause, 0) + 1
                bar.set_postfix(failures)
            if writer.num_demos >= num_demos:
                return writer
            if episode + 1 >= max_attempts:
                raise ConfigError(
                    f"PvP collected {writer.num_demos} of {num_demos} demonstrations in "
                    f"{episode + 1} episodes (dataset.max_attempts={max_attempts}); failures by "
                    f"cause: {failures}. Kept in {path}; raise max_attempts to go on."
                )
    return writer
