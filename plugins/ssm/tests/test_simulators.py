"""The chapter 3 simulators render real MuJoCo frames, replay under a seed and obey actions."""

import functools

import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl.validation import check_kwargs
from robossl_ssm.simulators import reseed
from robossl_ssm.simulators.pendulum import make_pendulum
from robossl_ssm.simulators.pushing import make_pushing
from robossl_ssm.simulators.reacher import make_reacher

MAKERS = {
    "pendulum": make_pendulum,
    "reacher": make_reacher,
    "reacher_velocity": functools.partial(make_reacher, control_mode="velocity", action_repeat=25),
    "pushing": make_pushing,
}
STATE_DIM = {"pendulum": 2, "reacher": 4, "reacher_velocity": 4, "pushing": 3}


def _rollout(env, actions):
    steps = [env.reset()] + [env.step(a) for a in actions]
    return [ts.observation for ts in steps]


def _actions(env, n, seed, scale=0.7):
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    half = (spec.maximum - spec.minimum) / 2
    return [
        np.clip(rng.normal(0, scale, spec.shape) * half, spec.minimum, spec.maximum)
        for _ in range(n)
    ]


@pytest.fixture(scope="module", params=sorted(MAKERS))
def sim(request):
    env = MAKERS[request.param](random_state=3)
    yield request.param, env
    env.close()


def test_observations_match_the_shared_interface(sim):
    name, env = sim
    obs = _rollout(env, _actions(env, 2, 0))
    spec = env.action_spec()
    assert np.all(np.isfinite(spec.minimum)) and np.all(np.isfinite(spec.maximum))
    for o in obs:
        assert o["image"].shape == (64, 64) and o["image"].dtype == np.uint8
        assert o["image"].std() > 2  # a real render, not a blank frame
        assert o["state"].shape == (STATE_DIM[name],) and np.all(np.isfinite(o["state"]))
        if name == "pushing":
            assert o["proprio"].shape == (32, 6) and o["force_torque"].shape == (32, 6)


def test_same_seed_replays_exactly_and_other_seed_differs(sim):
    name, env = sim
    actions = _actions(env, 3, 1)
    reseed(env, 11)
    first = _rollout(env, actions)
    fresh = MAKERS[name](random_state=11)
    again = _rollout(fresh, actions)
    fresh.close()
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a["image"], b["image"])
        np.testing.assert_array_equal(a["state"], b["state"])
    reseed(env, 12)
    other = env.reset().observation
    assert not np.array_equal(other["image"], first[0]["image"])


def test_actions_move_the_state(sim):
    name, env = sim
    spec = env.action_spec()
    finals = []
    for action in (spec.minimum, spec.maximum):
        reseed(env, 5)
        finals.append(_rollout(env, [action] * 6)[-1])
    assert np.abs(finals[0]["state"] - finals[1]["state"]).max() > 0.05
    assert np.abs(finals[0]["image"].astype(int) - finals[1]["image"]).sum() > 0


def test_pushing_tip_drives_the_plate_and_the_wrist_feels_it():
    env = make_pushing(random_state=0)
    forward = np.array([env.action_spec().maximum[0], 0.0])
    obs = _rollout(env, [forward] * 6)
    plate = obs[-1]["state"]
    assert plate[0] > 0.03  # pushed along +x
    contact_force = np.abs(np.concatenate([o["force_torque"][:, 0] for o in obs[1:]]))
    assert contact_force.max() > 0.1
    # The high-rate proprioception is consistent: positions integrate the velocities.
    window = obs[-1]["proprio"]
    dt = 0.25 / 32
    np.testing.assert_allclose(np.diff(window[:, 0]), window[1:, 3] * dt, atol=2e-4)
    env.close()


@pytest.mark.parametrize(
    "make, kwargs, key",
    [
        (make_pendulum, {"action_repeat": 0}, "action_repeat"),
        (make_reacher, {"image_size": 2.5}, "image_size"),
        (make_reacher, {"control_mode": "force"}, "control_mode"),
        (make_reacher, {"max_speed": 0.0}, "max_speed"),
        (make_pushing, {"substeps": -1}, "substeps"),
        (make_pushing, {"control_timestep": 0.0}, "control_timestep"),
    ],
)
def test_bad_arguments_raise_config_error_naming_them(make, kwargs, key):
    with pytest.raises(ConfigError, match=key):
        make(**kwargs)  # called directly: the factories validate their own arguments
    with pytest.raises(ConfigError, match=f"simulator.{key}"):
        check_kwargs(make, kwargs, "simulator")  # what the core does before building


def test_velocity_reacher_tracks_commanded_joint_velocities_at_half_a_second():
    env = make_reacher(random_state=0, control_mode="velocity", action_repeat=25)
    assert env.control_timestep() == pytest.approx(0.5)
    np.testing.assert_array_equal(env.action_spec().maximum, [1.0, 1.0])
    ts = env.reset()
    for u in ([1.0, -0.5], [0.3, 0.3], [-0.6, 0.0]):
        q = ts.observation["state"][:2].copy()
        ts = env.step(np.array(u))
        moved = ts.observation["state"][:2] - q
        moved[0] = (moved[0] + np.pi) % (2 * np.pi) - np.pi  # the shoulder angle wraps
        np.testing.assert_allclose(moved / 0.5, u, atol=0.02)  # kinematic to within 2 %
    q = ts.observation["state"][:2].copy()
    np.testing.assert_allclose(env.step(np.zeros(2)).observation["state"][:2], q, atol=2e-3)
    env.close()


def test_velocity_reacher_holds_the_wrist_inside_its_limit():
    # A stiff servo pushed MuJoCo's soft limit of the light arm 1.3 rad past 160 degrees.
    env = make_reacher(random_state=0, control_mode="velocity", action_repeat=25)
    env.reset()
    limit = env.physics.named.model.jnt_range["wrist", 1]
    wrist = [env.step(np.array([0.0, 1.0])).observation["state"][1] for _ in range(12)]
    assert max(wrist) == pytest.approx(limit, abs=0.02)
    assert max(wrist) <= limit + 0.01
    env.close()


@pytest.mark.parametrize(
    "experiment, mode, seconds", [("reacher", "torque", 0.1), ("reacher_velocity", "velocity", 0.5)]
)
def test_reacher_experiments_compose_their_control_and_the_mpc_protocols(experiment, mode, seconds):
    from omegaconf import OmegaConf

    from robossl.testing import compose_config

    cfg = compose_config(f"experiment=ssm/{experiment}")
    kwargs = OmegaConf.to_container(cfg.simulator)
    assert kwargs.pop("name") == "ssm.reacher"
    env = make_reacher(**kwargs)
    assert env.control_timestep() == pytest.approx(seconds)
    assert kwargs.get("control_mode", "torque") == mode
    env.close()
    mpc = cfg.evaluators.ssm.mpc
    assert list(mpc.settings[0]) == [0, 0] and list(mpc.alternate) == [2, 2]
    assert (mpc.steps, mpc.horizon) == (24, 9)
    if experiment == "reacher_velocity":  # the dissertation's experiment: section 3.8's settings
        model = cfg.model
        assert (model.hidden_size, model.weight_norm, model.rnn_grad_clip) == (256, True, 0.5)
        assert cfg.dataset.batch_size == 32
