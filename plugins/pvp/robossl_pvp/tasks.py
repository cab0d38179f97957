"""The PvP tasks (section 5.4): loading a dish rack and setting a table, on dm_control composer.

The entities say what things are (:mod:`robossl_pvp.entities`); a task says what happens: it
builds the scene, varies the objects per episode from the ``random_state`` composer passes
in, starts every object in its goal pose (PvP collects by retrieving objects that already
sit where they belong), and judges success on the simulator state. It is also the one door
to the physics for collection, evaluators and policy rollouts (README's task API):
:meth:`PvpTask.servo` runs the impedance controller, :meth:`PvpTask.tactile` reads the pads,
:meth:`PvpTask.scene_rgbd` renders the planning camera, and the arm's own
:meth:`~robossl_robots.panda.PandaArm.in_collision` (``task.panda.in_collision``) checks a
configuration for the motion planner.

Actions (``env.step``) are README's 7 floats at 5 Hz: a relative end-effector motion in the
current end-effector frame (translation, rotation vector) and a gripper closure; each is
applied by moving the impedance controller's reference from the measured pose to the
commanded one with a minimum-jerk profile over the 0.2 s control step. Consecutive actions
chain on the previous step's commanded pose, not on the measured one: the arm lags its
reference by ~1/sqrt(Kp) (30 ms), and restarting from the measured pose would lose that lag at
every step (a quarter of each 2 cm step, measured), so a reversed demonstration would not
retrace its path. When the measured pose is more than :attr:`PvpTask.chain_limit` from the
commanded one (the arm is blocked), the next action starts from the measured pose instead.

The controller writes ``physics.data.ctrl`` and every reading comes from ``physics.data``:
a write through an MJCF binding marks ``mjcf.Physics`` dirty, and its next bound read would
run ``mj_forward`` in the middle of a control step (see ``robossl_ssm.simulators.pushing``).
"""

from __future__ import annotations

import collections
import dataclasses
from typing import Annotated, NamedTuple

import mujoco
import numpy as np
import trimesh
from annotated_types import Ge, Le
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from robossl.errors import ConfigError
from robossl.validation import PositiveFloat, PositiveInt, validated
from robossl_pvp.control import (
    STIFF,
    ImpedanceController,
    Stiffness,
    interpolate_pose,
    min_jerk,
    pose_error,
)
from robossl_pvp.entities import (
    COLOURS,
    Bowl,
    Coaster,
    Cup,
    Panda,
    Plate,
    PvpObject,
    SceneCamera,
    Table,
    Workspace,
)
from robossl_pvp.entities import DishRack as Rack
from robossl_pvp.entities.panda import HOME_QPOS
from robossl_pvp.tactile import TactileReading, TactileSensor

__all__ = [
    "DishRack",
    "PadContact",
    "PlacedObject",
    "PvpTask",
    "SceneView",
    "TableSetting",
    "make_dish_rack",
    "make_table_setting",
]

RandomState = int | np.random.RandomState | None
ImageSize = Annotated[int, Ge(16), Le(1024)]

_BASE = np.array([-0.55, 0.0, 0.0])  # the arm's base on the table
_REACH = 0.78  # horizontal reach (m) from the base beyond which a slot counts as unreachable
_SETTLE = 0.3  # seconds the objects settle into their goal poses at episode start


@dataclasses.dataclass(frozen=True)
class PlacedObject:
    """An object PvP picks and places: its name, kind, mesh (object frame) and goal pose."""

    name: str
    kind: str
    mesh: trimesh.Trimesh
    goal_pose: np.ndarray


class SceneView(NamedTuple):
    """One render of the scene camera (OpenCV camera convention: x right, y down, z ahead).

    ``masks`` maps every object's name to its ``(H, W)`` bool segmentation mask.
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    masks: dict[str, np.ndarray]


@dataclasses.dataclass(frozen=True)
class PadContact:
    """Solver parameters of the finger-pad/object contacts alone (explicit ``<pair>``s).

    The sliding friction of each pair is the object's own coefficient, copied after every
    compile (the objects' friction varies per episode); these set what the pair adds to it.
    With ``torsional`` 0.005 (the objects' own) and MuJoCo's defaults for the rest, the
    pairs reproduce the dynamic contacts exactly (same creep and test values, measured).
    ``torsional`` is 0.05 instead: under the pyramidal cone a held plate turned in the hand
    at 2.3-3.8 deg/s about the pads' axis (a retrieval turned it 9-15 deg, ending episodes
    misplaced); at 0.05 it turns 0.1-1.4 deg/s on the same seeds, while a shallow grasp
    still slips out, a stiff grasp still preloads the plate and the tactile areas are
    unchanged (plugins/pvp/docs/results.md). It stands for the larger, softer patch of the
    dissertation's gel pads; the box pads here are 16 x 8 mm. Damping of the friction rows
    (``solreffriction``) does nothing under the pyramidal cone, and stiffer ``solimp`` or
    ``solref`` help the turn less (measured). A held plate still slides ~5 mm along the pads over a
    retrieval; a stiffer ``solimp`` (0.95/0.99 or 0.99/0.999) cuts that to 2-3 mm but also
    removes the stiff-grasp preload of section 5.4.1 (0.5 mm instead of 6.7), so it is not
    used (measured, plugins/pvp/docs/results.md).

    Attributes:
        condim: contact dimensionality (3: no torsion, 4: torsional, 6: also rolling).
        torsional: torsional friction coefficient (m).
        rolling: rolling friction coefficient (m), used with ``condim`` 6.
        solref: time constant and damping ratio of the contact (all its rows).
        solreffriction: the same for the friction rows only; ``(0, 0)``: as ``solref``.
        solimp: impedance ``(dmin, dmax, width, midpoint, power)``.
    """

    condim: int = 4
    torsional: float = 0.05
    rolling: float = 0.0001
    solref: tuple[float, float] = (0.02, 1.0)
    solreffriction: tuple[float, float] = (0.0, 0.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)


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
        self.arena.attach(self.panda, self.arena.mjcf_model.worldbody.add("site", pos=_BASE))
        self.arena.attach(self.scene_camera)
        self.controller = ImpedanceController(self.panda, HOME_QPOS)
        self.tactile_sensor = TactileSensor()
        self.step_stiffness = STIFF
        self.image_size = image_size
        self._objects: list[PvpObject] = []
        self._targets: list[PvpObject] = []
        self._goals: dict[str, np.ndarray] = {}
        self.set_timesteps(control_timestep, 0.002)
        self._reference = (np.eye(4), np.eye(4), 0.0, 1.0)
        self._chain = False

    # ----- scene -----------------------------------------------------------------------

    def _add_object(self, obj: PvpObject, target: bool = True) -> PvpObject:
        """Add a free object; ``target``: one PvP picks and places (else a support)."""
        self.arena.add_free_entity(obj)
        for geom in obj.geoms:
            for pad in self.panda.pads:
                self.arena.mjcf_model.contact.add("pair", geom1=pad, geom2=geom)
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
        self._set_pad_contacts(physics)

    def _set_pad_contacts(self, physics) -> None:
        """Give every pad/object pair the object's sliding friction and :attr:`pad_contact`."""
        model, contact = physics.model, self.pad_contact
        sliding = model.geom_friction[model.pair_geom2, 0]
        model.pair_friction[:] = np.column_stack(
            [sliding, sliding, np.full_like(sliding, contact.torsional)]
            + [np.full_like(sliding, contact.rolling)] * 2
        )
        model.pair_dim[:] = contact.condim
        model.pair_solref[:] = contact.solref
        model.pair_solreffriction[:] = contact.solreffriction
        model.pair_solimp[:] = contact.solimp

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
        words = target.strip().lower()
        singular = words[:-1] if words.endswith("s") else words
        names = [o.name for o in self._targets]
        if words in names:
            return [words]
        if singular == "object":
            return names
        found = [o.name for o in self._targets if singular in (o.kind, o.colour)]
        if found:
            return found
        kinds = sorted({o.kind for o in self._targets})
        colours = sorted({o.colour for o in self._targets})
        raise ConfigError(
            f"no object in the scene answers to {target!r}: objects {names}, kinds {kinds}, "
            f"colours {colours} (or 'objects')"
        )

    #: Colours an episode may give the objects (they name them: ``"blue plate"``).
    episode_colours: tuple[str, ...] = tuple(sorted(COLOURS))

    def check_target(self, target: str) -> None:
        """Refuse a language target that no episode of this task can answer to.

        Unlike :meth:`resolve_target` (this episode's objects), a colour counts when any
        episode may draw it, so a run is refused only for a target it could never pick.

        Raises:
            ConfigError: the target names no kind or drawable colour of the targets.
        """
        words = target.strip().lower()
        singular = words[:-1] if words.endswith("s") else words
        kinds = sorted({o.kind for o in self._targets})
        colour, _, kind = singular.rpartition(" ")
        if singular == "object" or singular in kinds or singular in self.episode_colours:
            return
        if colour in self.episode_colours and kind in kinds:
            return
        raise ConfigError(
            f"no object of this task can answer to {target!r}: target kinds {kinds}, colours "
            f"{list(self.episode_colours)}, '<colour> <kind>' or 'objects'"
        )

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
        self.panda.command_gripper(physics, gripper)
        self._set_reference(physics, target_pose, duration)
        self._chain = False
        stiffness = stiffness or STIFF
        dt = physics.model.opt.timestep
        steps = int(round((duration + hold) / dt))
        period = np.inf if record_hz is None else 1.0 / record_hz
        samples, next_sample = [], 0.0 if record_hz else np.inf
        start = physics.data.time
        for _ in range(steps + 1):
            t = physics.data.time - start
            if t >= next_sample - 1e-9:
                samples.append((t, self.ee_pose(physics)))
                next_sample += period
            if _ == steps:
                break
            self._track(physics, stiffness)
            physics.step()
        return samples

    def tactile(self, physics) -> TactileReading:
        """Both finger pads' contact images and contact areas."""
        return self.tactile_sensor.read(physics)

    def scene_rgbd(self, physics, height: int = 240, width: int = 320) -> SceneView:
        """Render the scene camera: colour, depth (m), intrinsics, pose and object masks."""
        camera = self._camera_id
        rgb = physics.render(height, width, camera_id=camera)
        depth = physics.render(height, width, camera_id=camera, depth=True)
        ids = physics.render(height, width, camera_id=camera, segmentation=True)
        geom_of = np.where(ids[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[..., 0], -1)
        masks = {name: np.isin(geom_of, geoms) for name, geoms in self._object_geoms.items()}
        fovy = np.deg2rad(physics.model.cam_fovy[camera])
        focal = height / 2 / np.tan(fovy / 2)
        K = np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1.0]])
        pose = np.eye(4)
        pose[:3, :3] = physics.data.cam_xmat[camera].reshape(3, 3) @ np.diag([1.0, -1, -1])
        pose[:3, 3] = physics.data.cam_xpos[camera]
        return SceneView(rgb, depth, K, pose, masks)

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
        t, r = self.action_bounds
        delta = np.eye(4)
        delta[:3, 3] = np.clip(action[:3], -t, t)
        rotvec = np.clip(action[3:6], -r, r)
        quat = np.empty(4)
        mujoco.mju_axisAngle2Quat(
            quat, rotvec / max(np.linalg.norm(rotvec), 1e-12), np.linalg.norm(rotvec)
        )
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, quat)
        delta[:3, :3] = mat.reshape(3, 3)
        self.panda.command_gripper(physics, action[6])
        self._set_reference(physics, self._action_base(physics) @ delta, self.control_timestep)
        self._chain = True

    def _action_base(self, physics) -> np.ndarray:
        """The pose an action is relative to: the last commanded one, unless the arm lags it."""
        measured, commanded = self.ee_pose(physics), self._reference[1]
        gap = pose_error(commanded, measured)
        close = np.linalg.norm(gap[:3]) <= self.chain_limit[0]
        close = close and np.linalg.norm(gap[3:]) <= self.chain_limit[1]
        return commanded if self._chain and close else measured

    def before_substep(self, physics, action, random_state) -> None:
        """One controller update per physics step."""
        self._track(physics, self.step_stiffness)

    def get_reward(self, physics) -> float:
        """Fraction of the objects in their goal poses."""
        return float(np.mean([self.object_in_goal(physics, o.name) for o in self._targets]))

    def _set_reference(self, physics, goal: np.ndarray, duration: float) -> None:
        self._reference = (self.ee_pose(physics), goal, physics.data.time, max(duration, 1e-9))

    def _track(self, physics, stiffness: Stiffness) -> None:
        start, goal, t0, duration = self._reference
        s = min_jerk((physics.data.time - t0) / duration)
        self.controller.apply(physics, interpolate_pose(start, goal, s), stiffness)

    def _body_id(self, name: str) -> int:
        try:
            return self._body_ids[name]
        except KeyError:
            raise ConfigError(
                f"no object named {name!r} in this scene; objects: {self.object_names}"
            ) from None


class DishRack(PvpTask):
    """Dish-rack loading: plates of varied radius, mass, friction and colour in rack slots.

    Each episode draws every plate's radius (8-11 cm), thickness (10-14 mm), mass
    (0.2-0.6 kg), friction coefficient (0.5-1.0) and a distinct colour, which names it
    (``"blue plate"``); plates fill the slots in order and settle, leaning on a tine; that
    settled pose is the plate's goal.
    """

    radius_range = (0.08, 0.11)
    thickness_range = (0.010, 0.014)
    mass_range = (0.2, 0.6)
    friction_range = (0.5, 1.0)

    def __init__(
        self,
        num_plates: int = 3,
        num_slots: int | None = None,
        colours: tuple[str, ...] | None = None,
        image_size: int = 128,
        control_timestep: float = 0.2,
    ):
        super().__init__(image_size=image_size, control_timestep=control_timestep)
        self.rack = Rack(num_slots=num_slots or num_plates)
        self.arena.attach(self.rack)
        self._colours = colours
        if colours is not None:
            self.episode_colours = tuple(colours[:num_plates])
        self.plates = [self._add_object(Plate(f"plate {i}", "white")) for i in range(num_plates)]

    def initialize_episode_mjcf(self, random_state) -> None:
        """Draw this episode's plates (their shape changes the model: composer recompiles)."""
        palette = self._colours or tuple(random_state.permutation(sorted(COLOURS)))
        for plate, colour in zip(self.plates, palette, strict=False):
            plate.configure(
                radius=random_state.uniform(*self.radius_range),
                thickness=random_state.uniform(*self.thickness_range),
                mass=random_state.uniform(*self.mass_range),
                friction=random_state.uniform(*self.friction_range),
            )
            plate.set_colour(colour)
            plate.name = f"{colour} plate"

    def _place_objects(self, physics, random_state) -> None:
        for slot, plate in enumerate(self.plates):
            pose = self.rack.slot_pose(slot, plate.radius, plate.thickness)
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, pose[:3, :3].ravel())
            plate.set_pose(physics, position=pose[:3, 3], quaternion=quat)
            plate.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))


class TableSetting(PvpTask):
    """Table setting: a bowl on a plate and a cup on a coaster (the bowl and cup are placed).

    Each episode draws the colours (naming the objects) and jitters the supports' positions
    by up to 2 cm; the bowl and cup start centred on their supports, their goals.
    """

    def __init__(self, image_size: int = 128, control_timestep: float = 0.2):
        super().__init__(image_size=image_size, control_timestep=control_timestep)
        self.plate = self._add_object(
            Plate("plate", "white", radius=0.11, thickness=0.01, mass=0.4), target=False
        )
        self.coaster = self._add_object(Coaster("coaster", "black"), target=False)
        self.bowl = self._add_object(Bowl("bowl", "red"))
        self.cup = self._add_object(Cup("cup", "blue"))
        self._centres = {"plate": np.array([0.0, -0.1]), "coaster": np.array([0.02, 0.14])}

    def initialize_episode_mjcf(self, random_state) -> None:
        """Draw the four colours (distinct) and name the objects after them."""
        colours = random_state.permutation(sorted(COLOURS))[:4]
        for obj, colour in zip(
            (self.plate, self.coaster, self.bowl, self.cup), colours, strict=True
        ):
            obj.set_colour(str(colour))
            obj.name = f"{colour} {obj.kind}"

    def _place_objects(self, physics, random_state) -> None:
        stacks = ((self.plate, self.bowl, self.plate.thickness), (self.coaster, self.cup, 0.006))
        for support, item, height in stacks:
            xy = self._centres[support.kind] + random_state.uniform(-0.02, 0.02, 2)
            lift = self.plate.thickness / 2 if support is self.plate else 0.0
            support.set_pose(physics, position=[*xy, lift + 0.0005], quaternion=[1, 0, 0, 0])
            item.set_pose(physics, position=[*xy, height + 0.001], quaternion=[1, 0, 0, 0])


def _environment(task: PvpTask, random_state: RandomState) -> composer.Environment:
    return composer.Environment(
        task,
        random_state=random_state,
        strip_singleton_obs_buffer_dim=True,
        recompile_mjcf_every_episode=True,
    )


@validated
def make_dish_rack(
    num_plates: PositiveInt = 3,
    image_size: ImageSize = 128,
    random_state: RandomState = None,
    num_slots: PositiveInt | None = None,
    colours: tuple[str, ...] | None = None,
    control_timestep: PositiveFloat = 0.2,
) -> composer.Environment:
    """A fresh dish-rack environment (``pvp.dish_rack``).

    Args:
        num_plates: plates in the rack, one per slot from the first.
        image_size: side of the square wrist-camera frame ``wrist_rgb``.
        random_state: seed or RandomState of the episodes' plates.
        num_slots: slots of the rack (default: one per plate).
        colours: the plates' colours in slot order (default: drawn per episode); they name
            the plates (``"blue plate"``).
        control_timestep: seconds per action (0.2: the dissertation's 5 Hz policy).

    Raises:
        ConfigError: more plates than slots or colours, an unknown colour, or a slot
            beyond the arm's reach.
    """
    slots = num_slots or num_plates
    if num_plates > slots:
        raise ConfigError(f"make_dish_rack: num_plates={num_plates} > num_slots={slots}")
    if num_plates > len(COLOURS):
        raise ConfigError(
            f"make_dish_rack: num_plates={num_plates}, but plates are named by colour and "
            f"there are {len(COLOURS)}: {sorted(COLOURS)}"
        )
    if colours is not None:
        _check_colours(colours, num_plates)
    task = DishRack(num_plates, slots, colours, image_size, control_timestep)
    _check_reach(task.rack.slot_y)
    return _environment(task, random_state)


@validated
def make_table_setting(
    image_size: ImageSize = 128,
    random_state: RandomState = None,
    control_timestep: PositiveFloat = 0.2,
) -> composer.Environment:
    """A fresh table-setting environment (``pvp.table_setting``): bowl on plate, cup on coaster."""
    return _environment(TableSetting(image_size, control_timestep), random_state)


def _check_colours(colours: tuple[str, ...], num_plates: int) -> None:
    unknown = [c for c in colours if c not in COLOURS]
    if unknown:
        raise ConfigError(f"make_dish_rack.colours: unknown {unknown}; valid: {sorted(COLOURS)}")
    if len(colours) != num_plates or len(set(colours)) != len(colours):
        raise ConfigError(
            f"make_dish_rack.colours: need {num_plates} distinct colours (they name the "
            f"plates), got {list(colours)}"
        )


def _check_reach(slot_y: np.ndarray) -> None:
    for slot, y in enumerate(slot_y):
        reach = float(np.hypot(-_BASE[0], y - _BASE[1]))
        if reach > _REACH:
            raise ConfigError(
                f"make_dish_rack: slot {slot} lies {reach:.2f} m from the arm's base, beyond "
                f"its reach ({_REACH} m); use fewer slots (num_slots)"
            )
