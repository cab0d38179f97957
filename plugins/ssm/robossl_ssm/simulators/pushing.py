"""Planar pushing of section 3.10.1, rebuilt in MuJoCo: vision, proprioception and force-torque.

The dissertation's data came from a PyBullet manipulator pushing a square plate, images at
~4 Hz and force-torque / proprioception at 120 Hz. Here a pusher tip moves in the plane under
velocity commands (u in R^2) and pushes a square plate that slides with Coulomb friction. One
control step lasts 0.25 s (4 Hz frames) and is 32 physics steps, at each of which the
proprioception (tip position and velocity, 6) and the wrist force-torque sensor (6) are sampled,
so every frame carries ``(32, 6)`` windows, the layout of the dissertation's concatenated
measurements. The plate pose is recorded for evaluation only.

Entities say what things are (:class:`Arena`, :class:`Plate`, :class:`Pusher` build MJCF),
:class:`PushTask` says what happens (episode initialisation, commands, reward), every hook takes
``(physics, random_state)``, and :class:`PushEnvironment` steps them as a ``dm_env``.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_control import mjcf
from dm_env import StepType, TimeStep, specs

from robossl.validation import PositiveFloat, PositiveInt, validated
from robossl_ssm.simulators import Duration, RandomState, to_gray

__all__ = ["Arena", "Plate", "PushEnvironment", "PushTask", "Pusher", "make_pushing"]

_CONTACT_BIT = 2  # only the tip and the plate collide (floor contact is modelled as friction)


def _per_physics(owner, name: str, physics, compute) -> np.ndarray:
    """``compute()`` as an index array, cached on ``owner`` for this physics.

    Binding MJCF elements costs more than a physics step, so entities resolve their indices
    into MuJoCo's arrays once per physics instead of at every one of the 32 substeps.
    """
    cache = getattr(owner, name, None)
    if cache is None or cache[0] is not physics:
        cache = (physics, np.array(compute()))
        setattr(owner, name, cache)
    return cache[1]


class Plate:
    """A square plate that slides and turns on the table (planar joints, Coulomb friction)."""

    def __init__(self, half_size: float = 0.05, mass: float = 0.4, friction: float = 0.3):
        self.mjcf_model = mjcf.RootElement(model="plate")
        body = self.mjcf_model.worldbody.add("body", name="plate", pos=[0, 0, 0.01])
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

    def qpos_indices(self, physics) -> np.ndarray:
        """Indices into ``physics.data.qpos`` of x, y and yaw (each joint has one)."""
        return _per_physics(self, "_qpos", physics, lambda: physics.bind(self.joints).qposadr)

    def pose(self, physics) -> np.ndarray:
        """``[x, y, yaw]`` of the plate (yaw wrapped to [-pi, pi))."""
        x, y, yaw = physics.data.qpos[self.qpos_indices(physics)]
        return np.array([x, y, (yaw + np.pi) % (2 * np.pi) - np.pi])


class Pusher:
    """A spherical tip on a planar gantry, velocity-controlled, with a wrist force-torque sensor.

    The tip is a child body welded to the gantry carriage; the ``force``/``torque`` sensors at
    its site measure what the carriage exerts on it, as a real wrist sensor does (contact plus
    the tip's weight and inertia).
    """

    def __init__(self, radius: float = 0.015, max_speed: float = 0.1, gain: float = 60.0):
        self.mjcf_model = mjcf.RootElement(model="pusher")
        carriage = self.mjcf_model.worldbody.add("body", name="carriage", pos=[0, 0, 0.01])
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
        for joint in self.joints:
            self.mjcf_model.actuator.add(
                "velocity",
                joint=joint,
                kv=gain,
                ctrlrange=[-max_speed, max_speed],
                forcerange=[-20, 20],
                forcelimited=True,
                ctrllimited=True,
            )
        sensors = self.mjcf_model.sensor
        self.proprio_sensors = [
            sensors.add("framepos", objtype="site", objname=site),
            sensors.add("framelinvel", objtype="site", objname=site),
        ]
        self.force_torque_sensors = [
            sensors.add("force", site=site),
            sensors.add("torque", site=site),
        ]

    def sensor_indices(self, physics) -> tuple[np.ndarray, np.ndarray]:
        """Indices into ``physics.data.sensordata`` of proprioception and force-torque.

        Resolved once per physics (see :func:`_per_physics`).
        """

        def indices(sensors):
            bound = physics.bind(sensors)
            return np.concatenate(
                [np.arange(a, a + d) for a, d in zip(bound.adr, bound.dim, strict=True)]
            )

        return indices(self.proprio_sensors), indices(self.force_torque_sensors)

    def actuator_indices(self, physics) -> np.ndarray:
        """Indices into ``physics.data.ctrl`` of the x and y servos."""
        actuators = self.mjcf_model.find_all("actuator")
        return _per_physics(self, "_ctrl", physics, lambda: physics.bind(actuators).element_id)

    def set_position(self, physics, xy: np.ndarray) -> None:
        """Place the tip at ``xy`` at rest."""
        physics.bind(self.joints).qpos = xy
        physics.bind(self.joints).qvel = 0.0


class Arena:
    """The table: a plain floor, a light and the fixed top camera; holds the other entities."""

    def __init__(self, view_center=(0.05, 0.0), view_height: float = 0.55):
        self.mjcf_model = mjcf.RootElement(model="push_arena")
        self.mjcf_model.option.integrator = "implicitfast"  # stiff velocity servos
        headlight = self.mjcf_model.visual.headlight
        headlight.ambient, headlight.diffuse, headlight.specular = [0.3] * 3, [0.3] * 3, [0] * 3
        self.mjcf_model.worldbody.add(
            "geom",
            type="plane",
            size=[1, 1, 0.1],
            rgba=[0.42, 0.42, 0.42, 1],
            contype=0,
            conaffinity=0,
        )
        self.mjcf_model.worldbody.add(
            "light",
            pos=[0, 0, 2],
            dir=[0, 0, -1],
            diffuse=[0.3] * 3,
            specular=[0] * 3,
            castshadow=False,  # a software shadow map costs ~3x the frame
        )
        fovy = 45.0  # camera distance so the view spans view_height metres
        distance = view_height / 2 / np.tan(np.deg2rad(fovy / 2))
        self.camera = self.mjcf_model.worldbody.add(
            "camera", name="top", pos=[view_center[0], view_center[1], distance], fovy=fovy
        )

    def attach(self, entity) -> None:
        """Attach an entity's MJCF model at the world origin."""
        self.mjcf_model.attach(entity.mjcf_model)


class PushTask:
    """Push the plate from a fixed start with the tip placed just behind it.

    The plate always starts at the origin (as in the dissertation); the tip starts on the
    plate's -x side at a random lateral offset and gap, so a random policy with a forward
    mean makes contact in most episodes.
    """

    state_names = ("plate_x", "plate_y", "plate_yaw")

    def __init__(self, substeps: int = 32, control_timestep: float = 0.25, image_size: int = 64):
        self.substeps = substeps
        self.control_timestep = control_timestep
        self.image_size = image_size
        self.arena, self.plate, self.pusher = Arena(), Plate(), Pusher()
        self.arena.attach(self.plate)
        self.arena.attach(self.pusher)
        self.arena.mjcf_model.option.timestep = control_timestep / substeps

    def initialize_episode(self, physics, random_state: np.random.RandomState) -> None:
        """Plate at the origin; tip behind it with a random lateral offset and gap."""
        physics.bind(self.plate.joints).qpos = 0.0
        physics.bind(self.plate.joints).qvel = 0.0
        gap = random_state.uniform(0.005, 0.03)
        lateral = random_state.uniform(-0.04, 0.04)
        self.pusher.set_position(physics, np.array([-0.05 - 0.015 - gap, lateral]))

    def before_step(self, physics, action: np.ndarray, random_state) -> None:
        """Velocity command for the tip, already clipped to the action spec."""
        physics.data.ctrl[self.pusher.actuator_indices(physics)] = action

    def sense(self, physics) -> tuple[np.ndarray, np.ndarray]:
        """One high-rate sample: tip position and velocity (world), wrist force and torque."""
        proprio = _per_physics(
            self, "_proprio", physics, lambda: self.pusher.sensor_indices(physics)[0]
        )
        force_torque = _per_physics(
            self, "_ft", physics, lambda: self.pusher.sensor_indices(physics)[1]
        )
        data = physics.data.sensordata
        return data[proprio], data[force_torque]

    def render(self, physics) -> np.ndarray:
        """The top-camera grayscale frame."""
        size = self.image_size
        return to_gray(physics.render(size, size, camera_id="top"))

    def get_reward(self, physics) -> float:
        """Distance the plate has travelled from its start (not used for learning)."""
        return float(np.linalg.norm(self.plate.pose(physics)[:2]))


class PushEnvironment(dm_env.Environment):
    """Steps a :class:`PushTask`: one action, ``substeps`` physics steps, one frame.

    Observations: ``image (64, 64) uint8``, ``proprio (32, 6)`` and ``force_torque (32, 6)``
    (the samples taken during the step that led to the frame; at reset the current reading
    repeated, as there is no history yet) and ``state`` = plate ``[x, y, yaw]``.
    """

    def __init__(self, task: PushTask, random_state=None, time_limit: float = float("inf")):
        self.task = task
        self.random_state = (
            random_state
            if isinstance(random_state, np.random.RandomState)
            else np.random.RandomState(random_state)
        )
        self.physics = mjcf.Physics.from_mjcf_model(task.arena.mjcf_model)
        self._max_steps = time_limit / task.control_timestep
        ranges = self.physics.bind(task.pusher.mjcf_model.find_all("actuator")).ctrlrange
        self._action_spec = specs.BoundedArray(
            (2,), np.float64, ranges[:, 0].copy(), ranges[:, 1].copy(), name="velocity"
        )
        self._steps = 0
        self._reset_next = True

    def reset(self) -> TimeStep:
        """Start an episode from the task's initial state."""
        with self.physics.reset_context():
            self.task.initialize_episode(self.physics, self.random_state)
        self._steps, self._reset_next = 0, False
        proprio, force_torque = self.task.sense(self.physics)
        windows = [np.repeat(x[None], self.task.substeps, 0) for x in (proprio, force_torque)]
        return dm_env.restart(self._observation(*windows))

    def step(self, action) -> TimeStep:
        """Apply the (clipped) velocity command for one control step."""
        if self._reset_next:
            return self.reset()
        spec = self.action_spec()
        action = np.clip(
            np.asarray(action, dtype=np.float64).reshape(spec.shape), spec.minimum, spec.maximum
        )
        self.task.before_step(self.physics, action, self.random_state)
        samples = []
        for _ in range(self.task.substeps):
            self.physics.step()
            samples.append(self.task.sense(self.physics))
        proprio, force_torque = (np.stack(x) for x in zip(*samples, strict=True))
        self._steps += 1
        observation = self._observation(proprio, force_torque)
        reward = self.task.get_reward(self.physics)
        if self._steps >= self._max_steps:
            self._reset_next = True
            return dm_env.truncation(reward, observation)
        return TimeStep(StepType.MID, reward, 1.0, observation)

    def _observation(self, proprio: np.ndarray, force_torque: np.ndarray) -> dict:
        return {
            "image": self.task.render(self.physics),
            "state": self.task.plate.pose(self.physics),
            "proprio": proprio,
            "force_torque": force_torque,
        }

    def action_spec(self) -> specs.BoundedArray:
        """Planar tip velocity command in m/s, bounded by the servos' control range."""
        return self._action_spec

    def observation_spec(self) -> dict:
        """Shapes and dtypes of the four observations."""
        size, window = self.task.image_size, self.task.substeps
        return {
            "image": specs.Array((size, size), np.uint8, name="image"),
            "state": specs.Array((3,), np.float64, name="state"),
            "proprio": specs.Array((window, 6), np.float64, name="proprio"),
            "force_torque": specs.Array((window, 6), np.float64, name="force_torque"),
        }

    def close(self) -> None:
        """Release the renderer."""
        self.physics.free()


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
        A :class:`PushEnvironment`.
    """
    task = PushTask(substeps=substeps, control_timestep=control_timestep, image_size=image_size)
    return PushEnvironment(task, random_state=random_state, time_limit=time_limit)
