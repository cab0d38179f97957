"""The PhotoBot studio: a composer Task with the camera-arm API of the plugin's README.

A room, a table with catalogue objects, optionally a posed mannequin on a stool, and the
Panda holding an RGB-D camera (:mod:`robossl_photobot.entities`). The scene is drawn once
from ``random_state`` when the task is built (same seed, same scene) and never changes on
``reset``, which only brings the arm home: a view-adjustment run keeps its scene.

The camera is moved by commanding the arm (:meth:`Studio.move_camera`): the target camera
pose becomes a flange goal of the DH Panda through the calibrated constant transforms
(:meth:`~robossl_photobot.entities.panda.PandaCamera.measure_calibration`), and the robot library's
:func:`~robossl_robots.reach.reachable_configuration` picks, among refined IK solutions, the
one nearest the current joints that reaches the pose, respects the limits and keeps the arm
and camera out of the scene. Motion is
kinematic (joints set, kinematics recomputed, no dynamics): a camera needs its pose, not a
trajectory. When no solution reaches the pose the camera stays where it is (as the robot
of section 6.4.2 did for poses outside its workspace) and the :class:`Move` says so; the
closest reachable pose is taken only when asked (``closest_if_unreached``). As a
``dm_env`` the action is likewise a joint configuration, set directly.

With ``vary`` each seed also draws its room (size, lighting), table (size, height, place)
and extra clutter (:class:`~robossl_photobot.entities.scene.SceneVariation`), so two seeds of
a preset share only what the preset names: the pairs of the evaluators cannot be matched
on walls or table.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass, field
from typing import Annotated, Literal

import mujoco
import numpy as np
from annotated_types import Gt, Lt
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from robossl.validation import PositiveInt, validated
from robossl_photobot import camera as cam
from robossl_photobot.entities import (
    HOME_QPOS,
    CatalogueObject,
    Mannequin,
    PandaCamera,
    Room,
    Stool,
    Table,
    sample_scene,
    sample_variation,
)
from robossl_photobot.entities.mannequin import pose_angles
from robossl_photobot.entities.scene import SceneSpec, SceneVariation, place_objects
from robossl_robots import robots
from robossl_robots.reach import reachable_configuration

__all__ = [
    "Move",
    "Part",
    "SceneInfo",
    "Studio",
    "StudioEnvironment",
    "View",
    "make_studio",
]

#: What ``random_state`` accepts: a seed, a RandomState, or None (fresh entropy).
RandomState = int | np.random.RandomState | None
SceneName = Literal[
    "mug_and_book",
    "mug_and_book_distractors",
    "plate_and_utensils",
    "plate_and_utensils_distractors",
    "human_and_cellphone",
    "confident_human",
]
Emotion = Literal["confident", "happy", "surprised"]

_TABLE_XY = np.array([0.85, 0.0])  # table centre, world frame (the arm's base at x = 0)
_PERSON_X = 1.35  # the mannequin sits behind the table, facing the arm
SCENE_CENTRE = np.array([0.95, 0.0, 0.9])  # between the table top and the person's head


@dataclass(frozen=True)
class View:
    """One RGB-D frame of the arm camera (OpenCV convention, see :mod:`~robossl_photobot.camera`).

    Attributes:
        rgb: ``(H, W, 3)`` uint8.
        depth: ``(H, W)`` float32 metres along the optical axis, 0 where nothing is hit.
        segmentation: ``(H, W)`` int32 segment ids (0 background: floor and walls).
        names: segment id -> class name (``table``, ``robot``, ``person``, ``mug``, ...);
            two mugs are two ids named ``mug``.
        T_world_camera: ``(4, 4)`` the camera pose of this frame.
    """

    rgb: np.ndarray
    depth: np.ndarray
    segmentation: np.ndarray
    names: dict[int, str]
    T_world_camera: np.ndarray


@dataclass(frozen=True)
class Move:
    """The outcome of :meth:`Studio.move_camera`.

    Attributes:
        reached: the camera is at the target within the tolerances.
        T_world_camera: where the camera is now (measured in MuJoCo after the move).
        error_m, error_deg: distance and rotation angle from the target.
        message: what happened, for a person (names the shortfall when not reached).
    """

    reached: bool
    T_world_camera: np.ndarray
    error_m: float
    error_deg: float
    message: str


@dataclass(frozen=True)
class SceneInfo:
    """What a detector and the scene's author would say about the scene (caption inputs).

    Attributes:
        objects: catalogue categories on the table, one entry per instance.
        people: 0 or 1.
        emotion: ``confident``/``happy``/``surprised``, ``none`` without a person.
        pose: ``{"archetype": name, <parameter>: degrees, ...}`` ({} without a person).
        scene: the preset's name or ``random``.
        colours: instance name -> colour name (``{"mug_0": "red"}``).
    """

    objects: list[str]
    people: int
    emotion: str
    pose: dict
    scene: str = "random"
    colours: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Part:
    """A rigid piece of a scene's subject: one catalogue object, or one body of the person.

    Attributes:
        key: what it is called in every scene of a preset (``mug_0``, ``person/torso``), so
            the same part can be found in another seed's scene.
        category: its class (``mug``, ``person``); instance names of clutter start with
            ``clutter_``.
        body: MuJoCo body id of its frame.
        size: ``(3,)`` metres per unit of its frame's axes (an object's footprint radius
            twice and its centre height; ones for the person), so a point in one mug's
            frame divided by its size and times another mug's lands on the same part of it.
    """

    key: str
    category: str
    body: int
    size: np.ndarray


class Studio(composer.Task):
    """The studio scene and the camera arm (see the module docstring).

    Args:
        image_size: image height in pixels.
        width: image width (default: square).
        fovy: the camera's vertical field of view, degrees.
        random_state: draws the scene.
        scene: a preset of :data:`~robossl_photobot.entities.scene.PRESETS`, or None (random).
        emotion: forces the person's emotion category (random scenes then have a person).
        ik_samples: bounds the IK candidates per camera move, ``min(16, ik_samples)``
            (``keep`` of :func:`~robossl_robots.reach.reachable_configuration`: random-seed
            restarts of the local IK solver).
        vary: draw the room, table, lighting and clutter too (see the module docstring).
        spec: a scene already drawn (:func:`~robossl_photobot.entities.sample_scene`) to build
            in place of drawing one: two studios of one spec hold other instances of the same
            things, each in its own room (the dense descriptors' cross-instance pairs).
    """

    def __init__(
        self,
        image_size: int = 128,
        width: int | None = None,
        fovy: float = 58.0,
        random_state: RandomState = None,
        scene: str | None = None,
        emotion: str | None = None,
        ik_samples: int = 32,
        vary: bool = False,
        spec: SceneSpec | None = None,
    ):
        rs = (
            random_state
            if isinstance(random_state, np.random.RandomState)
            else (np.random.RandomState(random_state))
        )
        self.height, self.width = int(image_size), int(width or image_size)
        self.ik_samples = ik_samples
        self.spec = spec or sample_scene(rs, scene, emotion)
        self.variation = sample_variation(rs) if vary else SceneVariation()
        var = self.variation
        self.room = Room(
            rs,
            half_extent=var.half_extent,
            height=var.height,
            offscreen=max(1024, self.height, self.width),
            light_gain=var.light_gain,
            light_shift=var.light_shift,
        )
        self.table = Table(rs, half_size=var.table_half_size, top_z=var.table_top_z)
        self.arm = PandaCamera(fovy=fovy)
        table_xy = _TABLE_XY + np.asarray(var.table_offset)
        self._attach(self.table, [*table_xy, 0.0], 0.0)
        self._attach(self.arm, [0.0, 0.0, 0.6], 0.0)
        self.mannequin = self.stool = None
        if self.spec.person:
            person_x = _PERSON_X + var.person_offset
            self.stool, self.mannequin = Stool(rs), Mannequin(rs, emotion=self.spec.emotion)
            self._attach(self.stool, [person_x + 0.02, 0.0, 0.0], 0.0)
            self._attach(self.mannequin, [person_x, 0.0, 0.0], np.pi)
        self.objects: list[CatalogueObject] = []
        counts: collections.Counter = collections.Counter()
        built = []
        for category in self.spec.objects:
            built.append(CatalogueObject(category, rs, f"{category}_{counts[category]}"))
            counts[category] += 1
        built += [CatalogueObject(c, rs, f"clutter_{i}") for i, c in enumerate(var.clutter)]
        layout = [*self.spec.layout, *[None] * len(var.clutter)]
        spots = place_objects(rs, [o.radius for o in built], layout, self.table.half_size)
        for obj, spot in zip(built, spots, strict=True):
            if spot is None:  # the table is full
                continue
            x, y, yaw = spot
            self._attach(obj, [table_xy[0] + x, table_xy[1] + y, self.table.top_z], yaw)
            self.objects.append(obj)
        self._segments = self._segment_entities()
        self._renderer: mujoco.Renderer | None = None
        self.set_timesteps(0.1, 0.01)
        self._target = HOME_QPOS.copy()

    def _attach(self, entity, pos, yaw: float) -> None:
        frame = self.room.attach(entity)
        frame.pos = pos
        frame.quat = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]

    def _segment_entities(self) -> list[tuple[str, list]]:
        segments = [
            ("background", self.room.background_geoms),
            ("table", self.table.geoms),
            ("robot", list(self.arm.mjcf_model.find_all("geom"))),
        ]
        if self.mannequin is not None:
            segments += [("chair", self.stool.geoms), ("person", self.mannequin.geoms)]
        return segments + [(obj.category, obj.geoms) for obj in self.objects]

    @property
    def root_entity(self) -> Room:
        """The room, holding everything else."""
        return self.room

    @property
    def observables(self) -> collections.OrderedDict:
        """``arm_qpos`` (7,) and ``camera_pose`` (4, 4); images come from :meth:`view`."""
        chosen = collections.OrderedDict(
            arm_qpos=observable.Generic(self.arm.qpos),
            camera_pose=observable.Generic(self.camera_pose),
        )
        for item in chosen.values():
            item.enabled = True
        return chosen

    def action_spec(self, physics) -> specs.BoundedArray:
        """The arm's joint configuration (radians), set kinematically at each step."""
        return specs.BoundedArray((7,), np.float64, self.arm.lower, self.arm.upper, name="qpos")

    def after_compile(self, physics, random_state) -> None:
        """Resolve indices, map geoms to segments, calibrate the DH Panda, pose everything."""
        self.arm.bind(physics)
        lookup = np.zeros(physics.model.ngeom + 1, np.int32)  # index -1 (no geom) -> 0
        for index, (_, geoms) in enumerate(self._segments):
            lookup[np.asarray(physics.bind(geoms).element_id)] = index
        self._segment_of_geom = lookup
        self._names = {i: name for i, (name, _) in enumerate(self._segments)}
        sites = {}
        if self.mannequin is not None:
            sites.update({f"person/{k}": s for k, s in self.mannequin.sites.items()})
        sites.update({obj.name: obj.centre for obj in self.objects})
        self._keypoint_names = list(sites)
        self._keypoint_ids = np.array([physics.bind(s).element_id for s in sites.values()], int)
        self._parts = self._subject_parts(physics)
        self.robot = robots.get("panda")
        self.calibration = self.arm.measure_calibration(physics, self.robot)
        self._pose_scene(physics)

    def _subject_parts(self, physics) -> dict[int, Part]:
        """geom id -> the :class:`Part` it belongs to, for the objects and the person."""
        parts: dict[int, Part] = {}
        for obj in self.objects:
            ids = np.atleast_1d(physics.bind(obj.geoms).element_id)
            body = int(physics.model.geom_bodyid[ids[0]])
            centre_z = float(obj.centre.pos[2])
            size = np.array([obj.radius, obj.radius, max(centre_z, 1e-3)])
            part = Part(obj.name, obj.category, body, size)
            parts.update({int(g): part for g in ids})
        if self.mannequin is not None:
            prefix = self.mannequin.mjcf_model.model + "/"
            for g in np.atleast_1d(physics.bind(self.mannequin.geoms).element_id):
                body = int(physics.model.geom_bodyid[g])
                name = physics.model.id2name(body, "body").removeprefix(prefix) or "root"
                parts[int(g)] = Part(f"person/{name}", "person", body, np.ones(3))
        return parts

    def subject_parts(self) -> dict[int, Part]:
        """geom id -> :class:`Part` of every geom of the objects and the person (the room,
        table, stool and arm have none): what a semantic match may land on."""
        return dict(self._parts)

    def _pose_scene(self, physics) -> None:
        if self.mannequin is not None:
            spec = self.spec
            self.mannequin.set_pose(
                physics, pose_angles(spec.emotion, spec.archetype, spec.parameters)
            )
        self._target = HOME_QPOS.copy()
        self.arm.set_qpos(physics, self._target)

    def initialize_episode(self, physics, random_state) -> None:
        """The arm at home, the mannequin in the scene's pose (the scene itself is fixed)."""
        self._pose_scene(physics)

    def before_step(self, physics, action, random_state) -> None:
        """Take the commanded joint configuration (clipped to the limits)."""
        self._target = np.clip(np.asarray(action, float), self.arm.lower, self.arm.upper)
        self.arm.set_qpos(physics, self._target)

    def after_substep(self, physics, random_state) -> None:
        """Hold the configuration: nothing drives the arm, so no step may move it."""
        physics.data.qpos[self.arm.qpos_index] = self._target
        physics.data.qvel[:] = 0.0

    def get_reward(self, physics) -> float:
        """No reward: the studio is a sensor platform."""
        return 0.0

    # ---- the camera API of the README --------------------------------------------------

    def intrinsics(self) -> np.ndarray:
        """``K (3, 3)`` of the arm camera at this image size."""
        return cam.intrinsics(self.arm.fovy, self.height, self.width)

    def camera_pose(self, physics) -> np.ndarray:
        """``T_world_camera`` (OpenCV convention) now."""
        return self.arm.camera_pose(physics)

    def view(self, physics) -> View:
        """Render RGB, depth (metres) and segmentation from the arm camera."""
        renderer = self._renderer_for(physics)
        renderer.update_scene(physics.data.ptr, camera=self.arm.camera_id)
        rgb = renderer.render().copy()
        renderer.enable_depth_rendering()
        depth = renderer.render().astype(np.float32)
        renderer.disable_depth_rendering()
        renderer.enable_segmentation_rendering()
        ids = renderer.render()
        renderer.disable_segmentation_rendering()
        far = physics.model.vis.map.zfar * physics.model.stat.extent
        depth[depth >= 0.999 * far] = 0.0
        geom = np.where(ids[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[..., 0], -1)
        segmentation = self._segment_of_geom[geom].astype(np.int32)
        return View(rgb, depth, segmentation, dict(self._names), self.camera_pose(physics))

    def geom_ids(self, physics) -> np.ndarray:
        """``(H, W)`` int32 MuJoCo geom id seen at each pixel of the arm camera, -1 for none
        (ground truth for semantic correspondences, :meth:`subject_parts`)."""
        renderer = self._renderer_for(physics)
        renderer.update_scene(physics.data.ptr, camera=self.arm.camera_id)
        renderer.enable_segmentation_rendering()
        ids = renderer.render()
        renderer.disable_segmentation_rendering()
        is_geom = ids[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        return np.where(is_geom, ids[..., 0], -1).astype(np.int32)

    def _renderer_for(self, physics) -> mujoco.Renderer:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(physics.model.ptr, self.height, self.width)
        return self._renderer

    def keypoints(self, physics) -> dict[str, np.ndarray]:
        """Labelled 3-D points in the world: ``person/head``, ``person/left_hand``,
        ``person/right_hand`` (with a person) and each object's centre by instance name."""
        xyz = physics.data.site_xpos[self._keypoint_ids]
        return {name: xyz[i].copy() for i, name in enumerate(self._keypoint_names)}

    def scene_info(self) -> SceneInfo:
        """The scene's caption inputs (what is there, the person's emotion and pose)."""
        spec = self.spec
        pose = {"archetype": spec.archetype, **spec.parameters} if spec.person else {}
        return SceneInfo(
            objects=[obj.category for obj in self.objects],
            people=int(spec.person),
            emotion=spec.emotion,
            pose=pose,
            scene=spec.name,
            colours={obj.name: obj.colour_name for obj in self.objects},
        )

    def move_camera(
        self,
        physics,
        T_world_camera: np.ndarray,
        tol_m: float = 1e-3,
        tol_deg: float = 0.5,
        closest_if_unreached: bool = False,
    ) -> Move:
        """Move the camera to ``T_world_camera`` by IK (see the module docstring).

        Args:
            T_world_camera: ``(4, 4)`` target pose, OpenCV convention.
            tol_m, tol_deg: how close counts as reached.
            closest_if_unreached: on an unreachable target, move to the closest reachable
                solution found instead of staying put.

        Returns:
            A :class:`Move`; an unreachable target leaves the camera where it was (or, with
            ``closest_if_unreached``, at the closest collision-free solution found).
        """
        target = np.asarray(T_world_camera, float)
        current = self.arm.qpos(physics)
        reach = reachable_configuration(
            self.robot,
            self.calibration,
            target,
            current,
            lambda q: self.arm.in_collision(physics, q),
            keep=min(16, self.ik_samples),
            pos_tol=tol_m,
            rot_tol=np.radians(tol_deg),
            closest_if_unreached=closest_if_unreached,
        )
        self._target = current if reach.q is None else reach.q
        self.arm.set_qpos(physics, self._target)
        pose = self.camera_pose(physics)
        error_m, error_deg = cam.pose_error(pose, target)
        reached = reach.q is not None and error_m < tol_m and error_deg < tol_deg
        if reached:
            message = f"reached the camera pose ({error_m * 1e3:.2f} mm, {error_deg:.3f} deg)"
        elif reach.q is None:
            message = (
                "no IK solution reaches the camera pose collision-free within the joint "
                "limits (outside the workspace); the camera did not move "
                f"({error_m * 1e3:.0f} mm, {error_deg:.1f} deg from the target)"
            )
        else:
            message = (
                "the camera pose is out of the arm's reach; moved to the closest "
                f"reachable pose, {error_m * 1e3:.0f} mm and {error_deg:.1f} deg away"
            )
        return Move(bool(reached), pose, error_m, error_deg, message)


class StudioEnvironment(composer.Environment):
    """Composer's environment for a :class:`Studio`: compiled once, no time limit."""

    def __init__(self, task: Studio, random_state: RandomState = None):
        super().__init__(
            task,
            random_state=random_state,
            recompile_mjcf_every_episode=False,
            strip_singleton_obs_buffer_dim=True,
        )


@validated
def make_studio(
    image_size: PositiveInt = 128,
    random_state: RandomState = None,
    scene: SceneName | None = None,
    emotion: Emotion | None = None,
    width: PositiveInt | None = None,
    fovy: Annotated[float, Gt(10), Lt(170)] = 58.0,
    ik_samples: Annotated[int, Gt(1)] = 32,
    vary: bool = False,
) -> StudioEnvironment:
    """Build a fresh studio (the ``photobot.studio`` simulator).

    Args:
        image_size: image height in pixels (and width unless ``width`` is given).
        random_state: seed or RandomState of the scene; the same seed gives the same scene.
        scene: a preset scene of Fig 6.7, or None for a random catalogue scene.
        emotion: the person's emotion category (random scenes then always have a person).
        width: image width in pixels (default: ``image_size``).
        fovy: vertical field of view of the arm camera, degrees.
        ik_samples: bounds the IK candidates per camera move, ``min(16, ik_samples)``
            (``keep`` of :func:`~robossl_robots.reach.reachable_configuration`: random-seed
            restarts of the local IK solver).
        vary: each seed also draws its room, table, lighting and clutter
            (:class:`~robossl_photobot.entities.scene.SceneVariation`).

    Returns:
        A :class:`StudioEnvironment`; its ``task`` is the :class:`Studio` with the camera API.
    """
    seed = (
        random_state
        if isinstance(random_state, np.random.RandomState)
        else (np.random.RandomState(random_state))
    )
    task = Studio(
        image_size=image_size,
        width=width,
        fovy=fovy,
        random_state=seed,
        scene=scene,
        emotion=emotion,
        ik_samples=ik_samples,
        vary=vary,
    )
    return StudioEnvironment(task, random_state=seed)
