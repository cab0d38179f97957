"""What the PvP tasks share (section 5.4): scene, observables, the task API, 5 Hz actions.

The entities say what things are (:mod:`robossl_pvp.entities`); a task says what happens: it
builds the scene, varies the objects per episode from the ``random_state`` composer passes
in, starts every object in its goal pose (PvP collects by retrieving objects that already
sit where they belong), and judges success on the simulator state. It is also the one door
to the physics for collection, evaluators and policy rollouts (README's task API), and it
hands each concern to its own module: the controller's moving reference
(:mod:`~robossl_pvp.tasks.reference`: :meth:`PvpTask.servo` and the actions), the pads'
contacts (:mod:`~robossl_pvp.tasks.contact`), the scene camera's render
(:mod:`~robossl_pvp.tasks.rendering`), the pads' tactile images (:mod:`robossl_pvp.tactile`)
and language targets (:mod:`~robossl_pvp.tasks.language`); the arm's own
:meth:`~robossl_robots.panda.PandaArm.in_collision` (``task.panda.in_collision``) checks a
configuration for the motion planner.

Actions (``env.step``) are README's 7 floats at 5 Hz: a relative end-effector motion in the
current end-effector frame (translation, rotation vector) and a gripper closure; each is
applied by moving the impedance controller's reference from the measured pose to the
commanded one with a minimum-jerk profile over the 0.2 s control step (chained as
:mod:`~robossl_pvp.tasks.reference` explains).

The controller writes ``physics.data.ctrl`` and every reading comes from ``physics.data``:
a write through an MJCF binding marks ``mjcf.Physics`` dirty, and its next bound read would
run ``mj_forward`` in the middle of a control step (see ``robossl_ssm.simulators.pushing``).
"""

from __future__ import annotations

import collections
import dataclasses

import mujoco
import numpy as np
import trimesh
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from robossl.errors import ConfigError
from robossl_pvp.control import STIFF, ImpedanceController, Stiffness
from robossl_pvp.entities import COLOURS, Panda, PvpObject, SceneCamera, Table, Workspace
from robossl_pvp.entities.panda import HOME_QPOS
from robossl_pvp.tactile import TactileReading, TactileSensor
from robossl_pvp.tasks import language
from robossl_pvp.tasks.contact import PadContact, add_pad_pairs, set_pad_contacts
from robossl_pvp.tasks.reference import ReferenceTracker, action_delta
from robossl_pvp.tasks.rendering import SceneView, render_scene

__all__ = ["BASE", "PlacedObject", "PvpTask"]

BASE = np.array([-0.55, 0.0, 0.0])  # the arm's base on the table
_SETTLE = 0.3  # seconds the objects settle into their goal poses at episode start


@dataclasses.dataclass(frozen=True)
class PlacedObject:
    """An object PvP picks and places: its name, kind, mesh (object frame) and goal pose."""

    name: str
    kind: str
    mesh: trimesh.Trimesh
    goal_pose: np.ndarray


class PvpTask(composer.Task):
    """What the two PvP tasks share: scene, controller, sensing, actions and success.

    Subclasses add their objects in ``__init__`` (:meth:`_add_object`), vary them in
    :meth:`initialize_episode_mjcf` and place them in :meth:`_place_objects`.
    """

    #: A placed object is in its goal when within this distance (m) and axis angle (rad).
    goal_tolerance = (0.015, np.deg2rad(8.0))
    #: Bounds of one action: translation (m, per axis), rotation (rad), gripper closure. The
    #: fastest 5 Hz steps of a reversed retrieval move 6-8 cm (the 30 cm leg to the clearance
    #: pose takes 1.2 s); a 5 cm bound clipped them and the place ended 1.7-4.1 cm short.
    action_bounds = (0.1, 0.5)
    #: Largest gap (m, rad) between measured and commanded pose an action still chains on:
    #: a blocked arm, not the 2.2-2.6 cm the arm lags its reference on those fastest steps.
    chain_limit = (0.04, 0.2)
    #: The pad/object contacts' solver parameters (:class:`PadContact`).
    pad_contact = PadContact()

    def __init__(self, image_size: int = 128, control_timestep: float = 0.2):
        self.arena = Workspace()
        self.table = Table()
        self.panda = Panda()
        self.scene_camera = SceneCamera()
        self.arena.attach(self.table)
        self.arena.attach(self.panda, self.arena.mjcf_model.worldbody.add("site", pos=BASE))
        self.arena.attach(self.scene_camera)
        self.controller = ImpedanceController(self.panda, HOME_QPOS)
        self.tactile_sensor = TactileSensor()
        self.step_stiffness = STIFF
        self.image_size = image_size
        self._objects: list[PvpObject] = []
        self._targets: list[PvpObject] = []
        self._goals: dict[str, np.ndarray] = {}
        self.set_timesteps(control_timestep, 0.002)
        self.reference = ReferenceTracker(self.controller, self.panda)

    # ----- scene -----------------------------------------------------------------------

    def _add_object(self, obj: PvpObject, target: bool = True) -> PvpObject:
        """Add a free object; ``target``: one PvP picks and places (else a support)."""
        self.arena.add_free_entity(obj)
        add_pad_pairs(self.arena.mjcf_model, self.panda.pads, obj.geoms)
        self._objects.append(obj)
        if target:
            self._targets.append(obj)
        return obj

    @property
    def root_entity(self) -> Workspace:
        """The workspace arena holding everything."""
        return self.arena

    @property
    def observables(self) -> collections.OrderedDict:
        """The observations by the names the demonstrations store (no entity prefixes)."""
        if not hasattr(self, "_chosen"):
            self._chosen = self._choose_observables()
        return self._chosen

    def _choose_observables(self) -> collections.OrderedDict:
        wrist = self.panda.observables.wrist_rgb
        wrist.configure(height=self.image_size, width=self.image_size)
        chosen = collections.OrderedDict(
            wrist_rgb=wrist,
            arm_qpos=self.panda.observables.arm_qpos,
            arm_qvel=self.panda.observables.arm_qvel,
            finger_qpos=self.panda.observables.finger_qpos,
            ee_pose=observable.Generic(lambda physics: self.ee_pose(physics).ravel()),
            object_poses=observable.Generic(self._object_poses_observation),
        )
        for item in chosen.values():
            item.enabled = True
        return chosen

    def _object_poses_observation(self, physics) -> np.ndarray:
        """``(N, 7)`` position and quaternion (w, x, y, z) of each target object."""
        rows = []
        for obj in self._targets:
            body = self._body_ids[obj.name]
            rows.append(np.concatenate([physics.data.xpos[body], physics.data.xquat[body]]))
        return np.array(rows)

    def after_compile(self, physics, random_state) -> None:
        """Resolve every index the controller, sensors and checks use, once per compile."""
        self.panda.bind_indices(physics)
        self.controller.after_compile(physics)
        self._body_ids = {o.name: int(physics.bind(o.body).element_id) for o in self._objects}
        self._object_geoms = {o.name: physics.bind(o.geoms).element_id for o in self._objects}
        all_object_geoms = np.concatenate(list(self._object_geoms.values()))
        self.tactile_sensor.after_compile(physics, self.panda.pad_ids, all_object_geoms)
        self._camera_id = int(physics.bind(self.scene_camera.camera).element_id)
        set_pad_contacts(physics, self.pad_contact)

    def initialize_episode(self, physics, random_state) -> None:
        """Arm at home with the gripper open, objects in their goals, settled; goals recorded."""
        self.panda.set_arm_qpos(physics, HOME_QPOS)
        self._place_objects(physics, random_state)
        physics.forward()
        self.servo(physics, self.ee_pose(physics), gripper=0.0, duration=_SETTLE)
        physics.data.time = 0.0
        self._goals = {o.name: self.object_pose(physics, o.name) for o in self._targets}

    def _place_objects(self, physics, random_state) -> None:
        raise NotImplementedError

    def put_back(self, physics, names) -> None:
        """A person's intervention: the named objects back in their goal poses, the arm at
        home with the gripper open, everything settled (the simulator's hands, used only
        where an uninterrupted collection says a person must step in)."""
        self.panda.set_arm_qpos(physics, HOME_QPOS)
        for obj in self._targets:
            if obj.name in names:
                goal = self._goals[obj.name]
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, goal[:3, :3].ravel())
                obj.set_pose(physics, position=goal[:3, 3], quaternion=quat)
                obj.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        physics.forward()
        self.servo(physics, self.ee_pose(physics), gripper=0.0, duration=_SETTLE)

    # ----- README's task API -----------------------------------------------------------

    @property
    def objects(self) -> list[PlacedObject]:
        """The objects to pick and place this episode, with meshes and goal poses."""
        return [
            PlacedObject(o.name, o.kind, o.mesh, self._goals.get(o.name, np.eye(4)).copy())
            for o in self._targets
        ]

    @property
    def object_names(self) -> list[str]:
        """Names of this episode's objects (``"blue plate"``), scene supports included."""
        return [o.name for o in self._objects]

    def resolve_target(self, target: str) -> list[str]:
        """Names of the target objects a language target means.

        ``"blue plate"`` (one object), ``"plate"``/``"plates"`` (a kind), ``"blue"`` (a
        colour), ``"object"``/``"objects"`` (all of them).

        Raises:
            ConfigError: nothing in the scene answers to ``target``; the message lists the
                object names, kinds and colours there are.
        """
        return language.resolve_target(target, self._targets)

    #: Colours an episode may give the objects (they name them: ``"blue plate"``).
    episode_colours: tuple[str, ...] = tuple(sorted(COLOURS))

    def check_target(self, target: str) -> None:
        """Refuse a language target that no episode of this task can answer to.

        Unlike :meth:`resolve_target` (this episode's objects), a colour counts when any
        episode may draw it, so a run is refused only for a target it could never pick.

        Raises:
            ConfigError: the target names no kind or drawable colour of the targets.
        """
        kinds = [o.kind for o in self._targets]
        language.check_target(target, kinds, self.episode_colours)

    def ee_pose(self, physics) -> np.ndarray:
        """The grip site's pose in the world, (4, 4)."""
        return self.controller.site_pose(physics)

    def arm_qpos(self, physics) -> np.ndarray:
        """The seven arm joint angles."""
        return physics.data.qpos[self.panda.qpos_index].copy()

    def object_pose(self, physics, name: str) -> np.ndarray:
        """An object's pose in the world, (4, 4)."""
        body = self._body_id(name)
        pose = np.eye(4)
        pose[:3, :3] = physics.data.xmat[body].reshape(3, 3)
        pose[:3, 3] = physics.data.xpos[body]
        return pose

    def object_in_goal(self, physics, name: str) -> bool:
        """Whether the object sits in its goal: position, and its symmetry axis's direction.

        Every object here is round, so a turn about its own axis leaves it placed.
        """
        if name not in self._goals:
            self._body_id(name)
            raise ConfigError(f"{name!r} is a support, not an object to place: {list(self._goals)}")
        pose, goal = self.object_pose(physics, name), self._goals[name]
        distance = np.linalg.norm(pose[:3, 3] - goal[:3, 3])
        angle = np.arccos(np.clip(pose[:3, 2] @ goal[:3, 2], -1.0, 1.0))
        return bool(distance <= self.goal_tolerance[0] and angle <= self.goal_tolerance[1])

    def servo(
        self,
        physics,
        target_pose: np.ndarray,
        gripper: float,
        stiffness: Stiffness | None = None,
        duration: float = 1.0,
        record_hz: float | None = None,
        hold: float = 0.0,
    ) -> list[tuple[float, np.ndarray]]:
        """Drive the grip site to ``target_pose`` under the impedance controller.

        The reference moves from the measured pose to the target with a minimum-jerk profile
        over ``duration`` seconds, then stays there for ``hold`` seconds (the arm lags its
        reference by about ``1 / sqrt(Kp)``); the gripper is commanded to ``gripper``
        (0 open, 1 closed) at the start.

        Returns:
            ``(t, pose)`` of the grip site every ``1 / record_hz`` s from ``t = 0`` (the
            dissertation's 120 Hz joint-encoder log), or ``[]`` without ``record_hz``.
        """
        return self.reference.servo(
            physics, target_pose, gripper, stiffness, duration, record_hz, hold
        )

    def tactile(self, physics) -> TactileReading:
        """Both finger pads' contact images and contact areas."""
        return self.tactile_sensor.read(physics)

    def scene_rgbd(self, physics, height: int = 240, width: int = 320) -> SceneView:
        """Render the scene camera: colour, depth (m), intrinsics, pose and object masks."""
        return render_scene(physics, self._camera_id, self._object_geoms, height, width)

    # ----- composer hooks: 5 Hz actions through the controller ---------------------------

    def action_spec(self, physics) -> specs.BoundedArray:
        """README's action: ``[dx, dy, dz, rx, ry, rz, gripper]`` (ee frame; m, rad; 0-1)."""
        t, r = self.action_bounds
        low = np.array([-t] * 3 + [-r] * 3 + [0.0])
        high = np.array([t] * 3 + [r] * 3 + [1.0])
        return specs.BoundedArray((7,), np.float64, low, high, name="relative_ee_action")

    def before_step(self, physics, action, random_state) -> None:
        """Turn a relative action into the reference's goal for the next control step."""
        action = np.asarray(action, dtype=np.float64).reshape(7)
        delta = action_delta(action, self.action_bounds)
        self.panda.command_gripper(physics, action[6])
        base = self.reference.action_base(physics, self.chain_limit)
        self.reference.set(physics, base @ delta, self.control_timestep)
        self.reference.chain = True

    def before_substep(self, physics, action, random_state) -> None:
        """One controller update per physics step."""
        self.reference.track(physics, self.step_stiffness)

    def get_reward(self, physics) -> float:
        """Fraction of the objects in their goal poses."""
        return float(np.mean([self.object_in_goal(physics, o.name) for o in self._targets]))

    def _set_reference(self, physics, goal: np.ndarray, duration: float) -> None:
        self.reference.set(physics, goal, duration)

    def _track(self, physics, stiffness: Stiffness) -> None:
        self.reference.track(physics, stiffness)

    def _body_id(self, name: str) -> int:
        try:
            return self._body_ids[name]
        except KeyError:
            raise ConfigError(
                f"no object named {name!r} in this scene; objects: {self.object_names}"
            ) from None
