"""The Panda entity: robosuite's MJCF located by metadata, one collision check that restores."""

import importlib.metadata

import numpy as np
import pytest
import torch
from dm_control import composer, mjcf

from robossl.errors import ConfigError
from robossl_robots import panda, robots
from robossl_robots.calibration import calibrate


@pytest.fixture(scope="module")
def arm_on_a_floor():
    arena = composer.Arena()
    arena.mjcf_model.worldbody.add("geom", name="floor", type="plane", size=[2, 2, 0.1])
    arm = panda.PandaArm()
    arena.attach(arm).pos = [0, 0, 0.01]
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    arm.bind_arm(physics)
    return arm, physics


def test_the_arm_has_seven_joints_and_link_zero_on_its_mount(arm_on_a_floor):
    arm, physics = arm_on_a_floor
    physics.forward()
    assert len(arm.joints) == 7 and len(arm.qpos_index) == 7
    np.testing.assert_allclose(arm.base_pose(physics)[:3, 3], [0, 0, 0.01], atol=1e-12)


def test_in_collision_finds_the_floor_and_restores_the_state(arm_on_a_floor):
    arm, physics = arm_on_a_floor
    up = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    physics.data.qpos[arm.qpos_index] = up
    physics.forward()
    state = physics.get_state().copy()
    xpos = physics.data.xpos.copy()
    assert not arm.in_collision(physics, up)
    down = up.copy()
    down[1] = 1.7  # shoulder forward: the hand through the floor
    assert arm.in_collision(physics, down)
    np.testing.assert_array_equal(physics.get_state(), state)
    np.testing.assert_array_equal(physics.data.xpos, xpos)


def test_the_dh_panda_matches_the_mjcf_up_to_base_and_tool(arm_on_a_floor):
    """The DH table and robosuite's joint zeros agree: a calibration with a known base holds."""
    arm, physics = arm_on_a_floor
    flange = int(physics.bind(arm.flange_body).element_id)

    def flange_at(q):
        physics.data.qpos[arm.qpos_index] = q
        physics.forward()
        T = np.eye(4)
        T[:3, :3] = physics.data.xmat[flange].reshape(3, 3)
        T[:3, 3] = physics.data.xpos[flange]
        return T

    dh = robots.get("panda")
    physics.forward()
    q = dh.sample(6, torch.Generator().manual_seed(0)).numpy()
    calibration = calibrate(flange_at, dh, q, base=arm.base_pose(physics), tol_m=1e-6)
    assert calibration.residual_m < 1e-6


def test_missing_robosuite_names_the_install_command(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    with pytest.raises(ConfigError, match="pip install --no-deps robosuite==1.5.2"):
        panda.panda_arm_xml()
    with pytest.raises(ConfigError, match="plugins/robots/install.sh"):
        panda.panda_gripper_xml()
