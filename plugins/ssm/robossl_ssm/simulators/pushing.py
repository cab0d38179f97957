"""Planar pushing of section 3.10.1, rebuilt in MuJoCo: vision, proprioception and force-torque.

The dissertation's data came from a PyBullet manipulator pushing a square plate, images at
~4 Hz and force-torque / proprioception at 120 Hz. Here a pusher tip moves in the plane under
velocity commands (u in R^2) and pushes a square plate that slides with Coulomb friction. One
control step lasts 0.25 s (4 Hz frames) and is 32 physics steps, at each of which the
proprioception (tip position and velocity, 6) and the wrist force-torque sensor (6) are sampled,
so every frame carries ``(32, 6)`` windows, the layout of the dissertation's concatenated
measurements. The plate pose is recorded for evaluation only.

Built on ``dm_control.composer``. The entities say what things are and what can be sensed on
them (:class:`Arena` with the table and the top camera, :class:`Plate`, :class:`Pusher`; each
builds its MJCF in ``_build`` and its observables in an ``Observables`` class beside it).
:class:`PushTask` says what happens: it places the tip from ``random_state``, turns actions
into servo commands, ends the episode, and picks and names the four observations, setting how
often each is sampled; composer's ``Environment`` (:class:`PushEnvironment`) steps them.

Sampling: a physics step here is MuJoCo's split step (``mj_step2`` of the previous state, then
``mj_step1`` of the new one, dm_control's ``legacy_step``), so after step ``k`` the position and
velocity sensors describe the new state while the force-torque sensor holds what
``mj_step2`` computed for the state before it, under the current command. The windows keep
exactly those readings. Nothing may call ``mj_forward`` between a step and its reading, or the
force-torque sample is recomputed at the new state (and equals the next step's): that is why
commands are written into ``physics.data`` rather than through an MJCF binding (a binding write
of ``ctrl`` marks ``mjcf.Physics`` dirty and its next bound read runs ``forward()``), and why
the sensor observables read ``physics.data.sensordata`` directly.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable
from dm_env import specs

from robossl.validation import PositiveFloat, PositiveInt, validated
from robossl_ssm.simulators import Duration, RandomState, to_gray

__all__ = [
    "Arena",
    "ArenaObservables",
    "GrayCamera",
    "Plate",
    "PlateObservables",
    "PushEnvironment",
    "PushTask",
    "Pusher",
    "PusherObservables",
    "SensorReadings",
    "make_pushing",
]

_CONTACT_BIT = 2  # only the tip and the plate collide (floor contact is modelled as friction)


class SensorReadings(observable.Observable):
    """The readings of some MJCF sensors, concatenated, straight from ``physics.data``.

    Their indices into ``sensordata`` are resolved once per episode (when composer asks for
    the callable), not at every physics step, and the read goes around ``mjcf.Physics``'s
    bindings, which would run ``forward()`` on a dirty physics (see the module docstring).
    """

    def __init__(self, sensors, update_interval=1, buffer_size=None, delay=None, aggregator=None):
        super().__init__(update_interval, buffer_size, delay, aggregator, corruptor=None)
        self._sensors = list(sensors)

    def _callable(self, physics):
        bound = physics.bind(self._sensors)
        index = np.concatenate(
            [np.arange(a, a + d) for a, d in zip(bound.adr, bound.dim, strict=True)]
        )
        data = physics.data
        return lambda: data.sensordata[index]


class GrayCamera(observable.MJCFCamera):
    """A camera rendered to ``(H, W)`` uint8 luma, the frames the models see."""

    @property
    def array_spec(self) -> specs.BoundedArray:
        """``(H, W)`` uint8 (declared, so composer need not render to learn the shape)."""
        return specs.BoundedArray((self.height, self.width), np.uint8, 0, 255)

    def _callable(self, physics):
        render = super()._callable(physics)
        return lambda: to_gray(render())


class Plate(composer.Entity):
    """A square plate that slides and turns on the table (planar joints, Coulomb friction)."""

    def _build(self, half_size: float = 0.05, mass: float = 0.4, friction: float = 0.3):
        self._mjcf_root = mjcf.RootElement(model="plate")
        body = self._mjcf_root.worldbody.add("body", name="plate", pos=[0, 0, 0.01])
        weight = mass * 9.81
        # Table friction acts on the planar joints: a force mu m g on the slides and, for a
        # uniform square, a torque of about mu m g times 0.38 of the side about the vertical.
        for name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
            body.add(
                "joint",
                name=name,
                type="slide",
                axis=axis,
                frictionloss=friction * weight,
                damping=0.5,
            )
        body.add(
            "joint",
            name="yaw",
            type="hinge",
            axis=[0, 0, 1],
            frictionloss=friction * weight * 0.38 * 2 * half_size,
            damping=0.01,
        )
        body.add(
            "geom",
            name="plate",
            type="box",
            size=[half_size, half_size, 0.01],
            mass=mass,
            rgba=[0.85, 0.85, 0.85, 1],
            contype=_CONTACT_BIT,
            conaffinity=_CONTACT_BIT,
            friction=[0.4, 0.005, 0.0001],
        )
        self.joints = [body.find("joint", name) for name in ("x", "y", "yaw")]

    def _build_observables(self) -> PlateObservables:
        return PlateObservables(self)

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The plate's MJCF model."""
        return self._mjcf_root

    def pose(self, physics) -> np.ndarray:
        """``[x, y, yaw]`` of the plate (yaw wrapped to [-pi, pi))."""
        x, y, yaw = physics.bind(self.joints).qpos
        return np.array([x, y, (yaw + np.pi) % (2 * np.pi) - np.pi])

    def set_pose(self, physics, pose) -> None:
        """Place the plate at ``[x, y, yaw]``, at rest."""
        physics.bind(self.joints).qpos = pose
        physics.bind(self.joints).qvel = 0.0


class PlateObservables(composer.Observables):
    """What can be observed of the plate: its pose (ground truth, for evaluation)."""

    @composer.observable
    def pose(self) -> observable.Generic:
        """``[x, y, yaw]``."""
        return observable.Generic(self._entity.pose)


class Pusher(composer.Entity):
    """A spherical tip on a planar gantry, velocity-controlled, with a wrist force-torque sensor.

    The tip is a child body welded to the gantry carriage; the ``force``/``torque`` sensors at
    its site measure what the carriage exerts on it, as a real wrist sensor does (contact plus
    the tip's weight and inertia).
    """

    def _build(self, radius: float = 0.015, max_speed: float = 0.1, gain: float = 60.0):
        self._mjcf_root = mjcf.RootElement(model="pusher")
        carriage = self._mjcf_root.worldbody.add("body", name="carriage", pos=[0, 0, 0.01])
        self.joints = [
            carriage.add("joint", name=name, type="slide", axis=axis, damping=0.1)
            for name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0]))
        ]
        carriage.add(
            "geom",
            type="sphere",
            size=[0.005],
            mass=0.5,
            contype=0,
            conaffinity=0,
            rgba=[0, 0, 0, 0],
        )
        tip = carriage.add("body", name="tip")
        tip.add(
            "geom",
            name="tip",
            type="sphere",
            size=[radius],
            mass=0.05,
            rgba=[0.02, 0.02, 0.02, 1],
            contype=_CONTACT_BIT,
            conaffinity=_CONTACT_BIT,
        )
        site = tip.add("site", name="wrist", size=[0.002])
        self.actuators = [
            self._mjcf_root.actuator.add(
                "velocity",
                joint=joint,
                kv=gain,
                ctrlrange=[-max_speed, max_speed],
                forcerange=[-20, 20],
                forcelimited=True,
                ctrllimited=True,
            )
            for joint in self.joints
        ]
        sensors = self._mjcf_root.sensor
        self.proprio_sensors = [
            sensors.add("framepos", objtype="site", objname=site),
            sensors.add("framelinvel", objtype="site", objname=site),
        ]
        self.force_torque_sensors = [
            sensors.add("force", site=site),
            sensors.add("torque", site=site),
        ]
        self._ctrl_index: np.ndarray | None = None

    def _build_observables(self) -> PusherObservables:
        return PusherObservables(self)

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The pusher's MJCF model (gantry, tip, servos and sensors)."""
        return self._mjcf_root

    def after_compile(self, physics, random_state) -> None:
        """Resolve the servos' indices into ``physics.data.ctrl`` (binding costs a step)."""
        self._ctrl_index = np.array(physics.bind(self.actuators).element_id)

    def command(self, physics, velocity: np.ndarray) -> None:
        """Set the x and y servos' velocity targets.

        Written into ``physics.data``, not through a binding (which would make the next
        sensor read recompute the force-torque reading; see the module docstring).
        """
        physics.data.ctrl[self._ctrl_index] = velocity

    def set_position(self, physics, xy: np.ndarray) -> None:
        """Place the tip at ``xy``, at rest."""
        physics.bind(self.joints).qpos = xy
        physics.bind(self.joints).qvel = 0.0


class PusherObservables(composer.Observables):
    """What the pusher senses: proprioception and the wrist force-torque sensor."""

    @composer.observable
    def proprio(self) -> SensorReadings:
        """Tip position and velocity in the world frame, 6."""
        return SensorReadings(self._entity.proprio_sensors)

    @composer.observable
    def force_torque(self) -> SensorReadings:
        """Wrist force and torque in the site frame, 6."""
        return SensorReadings(self._entity.force_torque_sensors)


class Arena(composer.Arena):
    """The table: a plain floor, a light and the fixed top camera; holds the other entities."""

    def _build(self, view_center=(0.05, 0.0), view_height: float = 0.55):
        self._mjcf_root = mjcf.RootElement(model="push_arena")
        self._mjcf_root.option.integrator = "implicitfast"  # stiff velocity servos
        headlight = self._mjcf_root.visual.headlight
        headlight.ambient, headlight.diffuse, headlight.specular = [0.3] * 3, [0.3] * 3, [0] * 3
        self._mjcf_root.worldbody.add(
            "geom",
            type="plane",
            size=[1, 1, 0.1],
            rgba=[0.42, 0.42, 0.42, 1],
            contype=0,
            conaffinity=0,
        )
        self._mjcf_root.worldbody.add(
            "light",
            pos=[0, 0, 2],
            dir=[0, 0, -1],
            diffuse=[0.3] * 3,
            specular=[0] * 3,
            castshadow=False,  # a software shadow map costs ~3x the frame
        )
        fovy = 45.0  # camera distance so the view spans view_height metres
        distance = view_height / 2 / np.tan(np.deg2rad(fovy / 2))
        self.camera = self._mjcf_root.worldbody.add(
            "camera", name="top", pos=[view_center[0], view_center[1], distance], fovy=fovy
        )

    def _build_observables(self) -> ArenaObservables:
        return ArenaObservables(self)


class ArenaObservables(composer.Observables):
    """What the arena sees: the top camera, in grayscale."""

    @composer.observable
    def top_camera(self) -> GrayCamera:
        """The top view (64x64 unless the task says otherwise)."""
        return GrayCamera(self._entity.camera, height=64, width=64)


class PushTask(composer.Task):
    """Push the plate from a fixed start with the tip placed just behind it.

    The plate always starts at the origin (as in the dissertation); the tip starts on the
    plate's -x side at a random lateral offset and gap, so a random policy with a forward
    mean makes contact in most episodes. The episode ends (truncated, discount 1) after
    ``time_limit`` seconds' worth of control steps.

    Observations: ``image (64, 64) uint8`` and ``state`` = plate ``[x, y, yaw]`` after the
    last physics step of a control step; ``proprio (32, 6)`` and ``force_torque (32, 6)``
    sampled after each of its physics steps (at reset the current reading repeated, as there
    is no history yet).
    """

    state_names = ("plate_x", "plate_y", "plate_yaw")

    def __init__(
        self,
        substeps: int = 32,
        control_timestep: float = 0.25,
        image_size: int = 64,
        time_limit: float = float("inf"),
    ):
        self.substeps, self.image_size = substeps, image_size
        self.arena, self.plate, self.pusher = Arena(), Plate(), Pusher()
        self.arena.attach(self.plate)
        self.arena.attach(self.pusher)
        self.set_timesteps(control_timestep, control_timestep / substeps)
        self._max_steps = time_limit / control_timestep
        self._observables = self._choose_observables()

    def _choose_observables(self) -> collections.OrderedDict:
        camera = self.arena.observables.top_camera
        camera.configure(height=self.image_size, width=self.image_size)
        n = self.substeps
        windows = {
            "update_interval": 1,
            "buffer_size": n,
            # keeps the window axis when n == 1 (the environment strips singleton buffers)
            "aggregator": lambda buffer: buffer.reshape(n, -1),
        }
        self.pusher.observables.proprio.configure(**windows)
        self.pusher.observables.force_torque.configure(**windows)
        chosen = collections.OrderedDict(
            image=camera,
            state=self.plate.observables.pose,
            proprio=self.pusher.observables.proprio,
            force_torque=self.pusher.observables.force_torque,
        )
        for item in chosen.values():
            item.enabled = True
        return chosen

    @property
    def root_entity(self) -> Arena:
        """The arena, holding the plate and the pusher."""
        return self.arena

    @property
    def observables(self) -> collections.OrderedDict:
        """The four observations, under the names the rollout data store them.

        Composer would add every entity observable under a prefixed name
        (``pusher/force_torque``); the data's names are part of the cache and the models.
        """
        return self._observables

    def action_spec(self, physics) -> specs.BoundedArray:
        """Planar tip velocity command in m/s, bounded by the servos' control range."""
        ranges = physics.bind(self.pusher.actuators).ctrlrange
        return specs.BoundedArray(
            (2,), np.float64, ranges[:, 0].copy(), ranges[:, 1].copy(), name="velocity"
        )

    def after_compile(self, physics, random_state) -> None:
        """Keep the action bounds (binding costs about a physics step)."""
        self._action_bounds = physics.bind(self.pusher.actuators).ctrlrange.T.copy()

    def initialize_episode(self, physics, random_state: np.random.RandomState) -> None:
        """Plate at the origin; tip behind it with a random lateral offset and gap."""
        self.plate.set_pose(physics, 0.0)
        gap = random_state.uniform(0.005, 0.03)
        lateral = random_state.uniform(-0.04, 0.04)
        self.pusher.set_position(physics, np.array([-0.05 - 0.015 - gap, lateral]))

    def before_step(self, physics, action, random_state) -> None:
        """Velocity command for the tip, clipped to the action spec."""
        low, high = self._action_bounds
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(low.shape), low, high)
        self.pusher.command(physics, action)

    def get_reward(self, physics) -> float:
        """Distance the plate has travelled from its start (not used for learning)."""
        return float(np.linalg.norm(self.plate.pose(physics)[:2]))

    def should_terminate_episode(self, physics) -> bool:
        """After ``time_limit`` seconds of control steps (counted in steps, not summed time)."""
        return round(physics.time() / self.control_timestep) >= self._max_steps


class PushEnvironment(composer.Environment):
    """Composer's environment with the settings a :class:`PushTask` needs.

    The model never changes between episodes (compiled once), windows at reset are padded
    with the first reading, single-sample buffers (image, state) carry no buffer axis, and
    the episode length is the task's (composer's own time limit is off).
    """

    def __init__(self, task: PushTask, random_state: RandomState = None):
        super().__init__(
            task,
            random_state=random_state,
            strip_singleton_obs_buffer_dim=True,
            recompile_mjcf_every_episode=False,
            delayed_observation_padding=composer.ObservationPadding.INITIAL_VALUE,
        )


@validated
def make_pushing(
    random_state: RandomState = None,
    substeps: PositiveInt = 32,
    control_timestep: PositiveFloat = 0.25,
    image_size: PositiveInt = 64,
    time_limit: Duration = float("inf"),
) -> PushEnvironment:
    """Build a fresh planar-pushing environment.

    Args:
        random_state: seed or RandomState of the tip's start (the plate always starts at 0).
        substeps: physics steps per frame, i.e. the window length of the high-rate sensors.
        control_timestep: seconds per action and frame (0.25 s: 4 Hz as in the dissertation).
        image_size: side of the square grayscale image.
        time_limit: episode length in seconds (infinite: the caller decides when to stop).

    Returns:
        A :class:`PushEnvironment` observing ``image``, ``state``, ``proprio`` and
        ``force_torque``.
    """
    task = PushTask(
        substeps=substeps,
        control_timestep=control_timestep,
        image_size=image_size,
        time_limit=time_limit,
    )
    return PushEnvironment(task, random_state=random_state)
