"""The PvP collection cycle (section 5.3.1): grasp, retrieve, reverse, roll out; eqs 5.1-5.5.

One call of :func:`collect_episode` is one cycle on a task whose objects stand in their
goals: view the scene, plan grasps on the language target, pick one at random, approach
through a pregrasp pose, close the gripper under compliant control (CCG), check the contact
area and regrasp deeper when it is small (TR), retrieve under rotational compliance through
the pregrasp to a clearance pose sampled around a fixed pose, recording the end-effector
pose at 120 Hz (eq 5.1). The dense retrieval is resampled at the policy's 5 Hz by nearest
time (5.2), reversed (5.3) and turned into relative actions (5.4; :mod:`robossl_pvp.reversal`);
the robot then plays those actions from the clearance pose back into the goal through
``env.step``, recording the wrist frames, and opens the gripper for N steps (5.5); it lets go
(retreats and returns to the viewing pose) and looks again.

Every decision is the robot's own, from its onboard signals: the scene camera's view
(:mod:`robossl_pvp.perception`), the pads' forces and contact images, the gripper's width
and the arm's joint encoders (the grip-site pose is their forward kinematics). A grasp
planner may read the simulator (:class:`~robossl_pvp.grasping.AntipodalPlanner`, on the
exact meshes: ``planner="mesh"``) or only the camera
(:class:`~robossl_pvp.grasping.PointCloudPlanner`: ``planner="point_cloud"``). A demo is kept
or discarded by :meth:`Collector.onboard_verdict` alone; the simulator's own test
(``object_in_goal``) is recorded beside it (``attrs["sim_in_goal"]``) only to score how
often the robot keeps a misplaced demo. :meth:`Collector.run_cycle` runs a cycle on the scene
as it is, so :mod:`robossl_pvp.cycle` chains them without a reset.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np
import torch

from robossl.errors import ConfigError
from robossl_pvp.control import COMPLIANT, STIFF, pose_error
from robossl_pvp.entities.panda import HOME_QPOS
from robossl_pvp.grasping import (
    AntipodalPlanner,
    Grasp,
    GraspPlanner,
    PointCloudPlanner,
    with_pose_error,
)
from robossl_pvp.motion import IKFailed, JointPlanner, MotionFailure
from robossl_pvp.noise import NoiseConfig, place_commands
from robossl_pvp.perception import Detection, detect
from robossl_pvp.retrieval import RetrievalConfig, nearer_turn, retrieval_legs
from robossl_pvp.reversal import place_actions, relative_actions, resample_nearest
from robossl_robots import robots
from robossl_robots.calibration import Calibration, calibrate
from robossl_robots.reach import reachable_configuration

__all__ = [
    "CAUSES",
    "PLANNERS",
    "CollectionConfig",
    "Collector",
    "EpisodeResult",
    "PickResult",
]


# -- the cycle --------------------------------------------------------------------------------
CAUSES = ("no_grasp", "ik_failed", "planning_failed", "unstable_grasp", "dropped", "place_rejected")
"""Why an episode is discarded, in the order the cycle can meet them; each is decided on the
robot's own signals (``place_rejected``: :meth:`Collector.onboard_verdict`)."""

PLANNERS = ("mesh", "point_cloud")
"""``CollectionConfig.planner``: grasps on the simulator's exact meshes and poses (an oracle
of the scene, named so), or on the scene camera's point cloud (sensed)."""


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
        planner: one of :data:`PLANNERS`; ``"mesh"`` reads the simulator's meshes and poses
            (the oracle kept for the demos the policy helper's runs were sized on),
            ``"point_cloud"`` only the scene camera.
        min_held_width: a gripper closed narrower than this (m) holds nothing; with a pad
            that lost contact, the object fell (``dropped``).
        keep_reach: the arm must end the place this close (m, deg) to the pose it grasped
            at, by its encoders; farther, the object met something first.
        keep_slip: the contact centroid may move this far (m) on either pad between the
            grasp and the end of the place (the object slid in the hand), half the
            placement's 1.5 cm position tolerance.
        keep_seen: after letting go, the camera must see the object's top
            (:attr:`~robossl_pvp.perception.Detection.top`) this close (m) to where it saw it
            before the pick (the placement's position tolerance).
        view_size: ``(height, width)`` of the scene camera's render the robot looks at.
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
    planner: str = "mesh"
    min_held_width: float = 0.002
    keep_reach: tuple[float, float] = (0.01, 5.0)
    keep_slip: float = 0.0075
    keep_seen: float = 0.015
    view_size: tuple[int, int] = (240, 320)
    grasp_noise_t: float = 0.0
    grasp_noise_deg: float = 0.0

    def __post_init__(self):
        if self.planner not in PLANNERS:
            raise ConfigError(
                f"CollectionConfig.planner={self.planner!r}: use one of {list(PLANNERS)} "
                "('mesh': grasps on the simulator's meshes, 'point_cloud': on the camera's view)"
            )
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
        planner: the grasp planner (default: the one ``config.planner`` names).
    """

    def __init__(
        self, env, config: CollectionConfig | None = None, planner: GraspPlanner | None = None
    ):
        self.env, self.config = env, config or CollectionConfig()
        if planner is None:
            planner = PointCloudPlanner() if self.config.planner == "point_cloud" else None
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
        self.env.random_state.seed(seed % 2**32)
        self.env.reset()
        return self.run_cycle(seed)

    def run_cycle(self, seed: int) -> EpisodeResult:
        """One cycle on the scene as it is now (no reset), its draws from ``seed``; the arm
        ends at the viewing pose with the gripper open. Never raises for a failed cycle."""
        rng = np.random.default_rng(seed)
        timings: dict[str, float] = {}
        try:
            result = self._cycle(rng, seed, timings)
        except MotionFailure as failure:
            result = EpisodeResult(failure.cause, detail=str(failure))
            self.let_go()
        result.timings = timings
        result.attrs.setdefault("seed", int(seed))
        return result

    def view(self) -> dict[str, Detection]:
        """What the scene camera sees now, by sensed name (``perception.detect``)."""
        task, physics = self.task, self.env.physics
        render = task.scene_rgbd(physics, *self.config.view_size)
        return {d.name: d for d in detect(render, {o.name: o.kind for o in task.objects})}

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
            return PickResult(picked.cause, picked.attrs.get("object"), detail=picked.detail)
        return PickResult(None, picked[0].scored_object, expert=self.expert_actions(picked[2]))

    # -- phases --------------------------------------------------------------------------
    def _plan(self, rng: np.random.Generator, seed: int) -> list[Grasp]:
        """The planner's grasps on ``config.target`` (none: the camera sees no such object),
        with the optional injected pose error."""
        cfg, task, physics = self.config, self.task, self.env.physics
        try:
            grasps = self.planner.plan(task, physics, cfg.target, rng)
        except ConfigError:
            if not isinstance(self.planner, PointCloudPlanner):
                raise
            grasps = []  # nothing the camera sees answers to the target
        errors = np.random.default_rng([int(seed), _GRASP_ERROR_STREAM])
        return with_pose_error(grasps, cfg.grasp_noise_t, cfg.grasp_noise_deg, errors)

    def _pick(self, rng: np.random.Generator, seed: int, timings: dict[str, float]):
        """Plan, reach, grasp and retrieve: ``(grasp, readings, retrieval log, attrs)``, or
        the failed episode's :class:`EpisodeResult`."""
        cfg = self.config
        clock = time.perf_counter()
        grasps = self._plan(rng, seed)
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
        attrs = {
            "target": grasp.target,
            "object": grasp.scored_object,
            "grasp_depth": grasp.depth,
            "regrasps": len(readings) - 1,
        }
        if not stable:
            return EpisodeResult(
                "unstable_grasp",
                attrs=attrs,
                tactile=readings,
                detail="contact area below threshold after the regrasp budget",
            )
        clock = time.perf_counter()
        retrieval, dropped = self._retrieve(rng)
        timings["retrieve"] = time.perf_counter() - clock
        if dropped:
            return EpisodeResult(
                "dropped",
                attrs=attrs,
                tactile=readings,
                detail=f"{grasp.target} left the pads during the retrieval",
            )
        return grasp, readings, retrieval, attrs

    def _cycle(self, rng: np.random.Generator, seed: int, timings: dict) -> EpisodeResult:
        cfg, task, physics = self.config, self.task, self.env.physics
        before = self.view()
        picked = self._pick(rng, seed, timings)
        if isinstance(picked, EpisodeResult):
            self.let_go()
            return picked
        grasp, readings, retrieval, attrs = picked
        clock = time.perf_counter()
        obs, actions, end = self._place(retrieval, rng)
        timings["place"] = time.perf_counter() - clock
        attrs["num_place_steps"] = len(actions) - cfg.num_open
        self.let_go()
        after = self.view()
        verdict = self.onboard_verdict(retrieval[0][1], readings[-1], end, before, after, grasp)
        attrs["sim_in_goal"] = task.object_in_goal(physics, grasp.scored_object)
        if verdict:
            return EpisodeResult("place_rejected", attrs=attrs, tactile=readings, detail=verdict)
        return EpisodeResult(None, obs, actions, attrs, readings)

    def onboard_verdict(self, grasp_pose, grasped, end, before, after, grasp) -> str:
        """Why the robot discards this demo ("" to keep it), from its own signals only.

        Args:
            grasp_pose: the grip site where the retrieval began (encoders).
            grasped: the tactile reading that accepted the grasp.
            end: ``(reading, grip-site pose)`` after the last closed place step.
            before, after: the camera's detections before the pick and after letting go.
            grasp: the grasp made (its sensed ``target`` name).
        """
        cfg = self.config
        reading, pose = end
        if float(reading.forces.min()) <= 0.0:
            return "a pad lost contact during the place"
        gap = pose_error(grasp_pose, pose)
        short_m, short_deg = (
            float(np.linalg.norm(gap[:3])),
            float(np.degrees(np.linalg.norm(gap[3:]))),
        )
        if short_m > cfg.keep_reach[0] or short_deg > cfg.keep_reach[1]:
            return f"the arm ended {short_m * 100:.1f} cm / {short_deg:.1f} deg from the grasp pose"
        slip = np.nanmax(np.abs(reading.centroids - grasped.centroids))
        if not np.isfinite(slip) or slip > cfg.keep_slip:
            return f"the contact moved {slip * 1000:.1f} mm on the pads"
        if grasp.target not in before or grasp.target not in after:
            return f"the camera does not see {grasp.target} before and after"
        shift = float(np.linalg.norm(after[grasp.target].top - before[grasp.target].top))
        if shift > cfg.keep_seen:
            return f"the camera sees {grasp.target} {shift * 100:.1f} cm from where it was"
        return ""

    def let_go(self) -> None:
        """Open the gripper, back off along the approach and return to the viewing pose.

        A transfer the planner cannot find (the arm is wedged) leaves the arm where it is;
        the next view or transfer shows it.
        """
        task, physics, cfg = self.task, self.env.physics, self.config
        pose = task.ee_pose(physics)
        task.servo(physics, pose, gripper=0.0, duration=0.1, hold=0.3)
        task.servo(physics, pose @ _offset(-cfg.pregrasp_offset), gripper=0.0, duration=0.6)
        with contextlib.suppress(MotionFailure):
            self._transfer(HOME_QPOS)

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

    def _retrieve(self, rng: np.random.Generator):
        """Through the pregrasp to a sampled clearance pose (:func:`retrieval_legs`: wrist
        compliant on the first leg only, fixed clearance orientation), logging the grip site
        at ``record_hz`` (eq 5.1). Returns the log and whether the object fell, by the robot's
        own signals: a pad without contact, or the gripper closed on nothing."""
        task, physics, cfg = self.task, self.env.physics, self.config
        start = task.ee_pose(physics)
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
        lost = float(task.tactile(physics).forces.min()) <= 0.0
        closed = task.panda.gripper_width(physics) < cfg.min_held_width
        return log, lost or closed

    def expert_actions(self, retrieval) -> np.ndarray:
        """Eqs 5.2-5.5 without noise: the place actions reversing ``retrieval``."""
        times, poses = zip(*retrieval, strict=True)
        place = resample_nearest(times, poses, 1.0 / self.config.policy_hz)[::-1]
        return place_actions(relative_actions(place), self.config.num_open)

    def _place(self, retrieval, rng: np.random.Generator):
        """Eqs 5.2-5.5: resample, reverse, relative actions, roll out through ``env.step``.

        Returns the wrist frames, the recorded actions and ``(tactile reading, grip-site
        pose)`` after the last closed step, before the gripper opens."""
        cfg, task, physics = self.config, self.task, self.env.physics
        times, poses = zip(*retrieval, strict=True)
        place = resample_nearest(times, poses, 1.0 / cfg.policy_hz)[::-1]
        noise = cfg.noise_config if cfg.noise else None
        executed, recorded = place_commands(place, rng if noise else None, noise)
        labels = place_actions(recorded, cfg.num_open)
        commands = place_actions(executed, cfg.num_open)
        frames = [self.wrist_frame()]
        closed = len(commands) - cfg.num_open
        end = (task.tactile(physics), task.ee_pose(physics)) if closed == 0 else None
        for i, command in enumerate(commands):
            step = self.env.step(command)
            if i + 1 < len(commands):
                frames.append(step.observation["wrist_rgb"])
            if i + 1 == closed:
                end = (task.tactile(physics), task.ee_pose(physics))
        return {"wrist_rgb": np.stack(frames)}, labels, end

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
