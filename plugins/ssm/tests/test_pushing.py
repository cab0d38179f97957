"""The composer pushing simulator samples its windows as bare split stepping does, per seed."""

import functools

import numpy as np
import pytest
from dm_control import mjcf

from robossl.sim import SimulatorSpec
from robossl_ssm.simulators import reseed, state_names
from robossl_ssm.simulators.pushing import make_pushing
from robossl_ssm.simulators.rollouts import collect_rollouts

FORWARD = np.array([0.1, 0.0])


def _run(env, actions, seed):
    reseed(env, seed)
    steps = [env.reset()] + [env.step(a) for a in actions]
    return [ts.observation for ts in steps]


@pytest.fixture(scope="module")
def env():
    env = make_pushing(random_state=0, substeps=8)
    yield env
    env.close()


def test_observation_spec_names_shapes_and_dtypes():
    for substeps in (32, 1):  # one sample per frame still has a window axis
        env = make_pushing(random_state=0, substeps=substeps, image_size=24)
        spec = env.observation_spec()
        assert list(spec) == ["image", "state", "proprio", "force_torque"]
        expected = {
            "image": ((24, 24), np.uint8),
            "state": ((3,), np.float64),
            "proprio": ((substeps, 6), np.float64),
            "force_torque": ((substeps, 6), np.float64),
        }
        assert {k: (s.shape, s.dtype) for k, s in spec.items()} == expected
        assert all(s.name == k for k, s in spec.items())
        for ts in (env.reset(), env.step(FORWARD)):
            assert {k: (np.shape(v), v.dtype) for k, v in ts.observation.items()} == expected
        action = env.action_spec()
        assert action.shape == (2,) and action.name == "velocity"
        np.testing.assert_array_equal(action.maximum, [0.1, 0.1])
        assert state_names(env) == ["plate_x", "plate_y", "plate_yaw"]
        env.close()


def test_windows_match_bare_split_stepping(env):
    """Sample k is sensordata right after physics step k, as a hand-written loop reads it.

    In particular nothing recomputes the force-torque (acceleration-stage) reading between
    a step and its sample: a binding write of ``ctrl`` would make the next bound read run
    ``mj_forward`` and turn sample 0 into a copy of sample 1.
    """
    task = env.task
    bare = mjcf.Physics.from_mjcf_model(task.root_entity.mjcf_model)
    ft = bare.bind(task.pusher.force_torque_sensors)
    proprio = bare.bind(task.pusher.proprio_sensors)
    index = np.concatenate([np.arange(a, a + d) for a, d in zip(ft.adr, ft.dim, strict=True)])
    index_p = np.concatenate(
        [np.arange(a, a + d) for a, d in zip(proprio.adr, proprio.dim, strict=True)]
    )
    ctrl = bare.bind(task.pusher.actuators).element_id
    reseed(env, 4)
    ts = env.reset()
    with bare.reset_context():
        bare.data.qpos[:] = env.physics.data.qpos
        bare.data.qvel[:] = env.physics.data.qvel
    np.testing.assert_array_equal(ts.observation["force_torque"], [bare.data.sensordata[index]] * 8)
    rng = np.random.default_rng(0)
    for _ in range(6):
        action = np.clip(FORWARD + rng.normal(0, 0.03, 2), -0.1, 0.1)
        obs = env.step(action).observation
        bare.data.ctrl[ctrl] = action
        samples = []
        for _ in range(task.substeps):
            bare.step()
            samples.append(bare.data.sensordata.copy())
        samples = np.array(samples)
        np.testing.assert_array_equal(obs["force_torque"], samples[:, index])
        np.testing.assert_array_equal(obs["proprio"], samples[:, index_p])
        np.testing.assert_array_equal(obs["state"], task.plate.pose(bare))
        assert not env.physics.is_dirty
    bare.free()


def test_force_torque_samples_differ_within_each_frame_in_contact(env):
    obs = _run(env, [FORWARD] * 8, seed=2)
    in_contact = 0
    for o in obs[1:]:
        window = o["force_torque"]
        if np.abs(window[:, 0]).max() > 0.1:
            in_contact += 1
            # no sample repeats its neighbour, the first one included
            assert np.all(np.abs(np.diff(window, axis=0)).max(axis=1) > 0)
    assert in_contact >= 3
    np.testing.assert_array_equal(obs[0]["force_torque"], obs[0]["force_torque"][[0] * 8])


def test_same_seed_replays_exactly_and_other_seeds_differ(env):
    actions = [np.array([0.08, 0.02 * (-1) ** t]) for t in range(5)]
    first = _run(env, actions, seed=7)
    fresh = make_pushing(random_state=7, substeps=8)
    again = _run(fresh, actions, seed=7)
    fresh.close()
    other = _run(env, actions, seed=8)
    for a, b in zip(first, again, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(first[-1]["force_torque"], other[-1]["force_torque"])
    assert not np.array_equal(first[0]["image"], other[0]["image"])


def test_time_limit_truncates_after_whole_control_steps_and_then_restarts():
    # 0.1 s steps of 3 substeps: summed physics time is not exactly k * 0.1
    env = make_pushing(random_state=0, substeps=3, control_timestep=0.1, time_limit=1.0)
    assert env.reset().first()
    kinds = [env.step(FORWARD) for _ in range(11)]
    assert [ts.last() for ts in kinds] == [False] * 9 + [True, False]
    assert kinds[9].discount == 1.0 and kinds[10].first()
    env.close()


def test_rollout_collection_in_process_is_a_function_of_the_seed():
    sim = SimulatorSpec.of(make_pushing, substeps=4, image_size=32)
    collect = functools.partial(
        collect_rollouts, sim, 2, 5, seed=3, action_mean=[0.5, 0.0], num_workers=0, progress=False
    )
    arrays, again = collect(), collect()
    assert arrays["image"].shape == (2, 5, 32, 32) and arrays["image"].dtype == np.uint8
    assert arrays["force_torque"].shape == arrays["proprio"].shape == (2, 5, 4, 6)
    assert arrays["state"].shape == (2, 5, 3) and arrays["action"].shape == (2, 5, 2)
    for key in arrays:
        np.testing.assert_array_equal(arrays[key], again[key])
    assert not np.array_equal(arrays["state"][0], arrays["state"][1])
