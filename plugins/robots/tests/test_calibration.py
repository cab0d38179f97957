"""Calibration: base and tool recovered exactly, a model with other joint zeros refused."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from robossl.errors import ConfigError
from robossl_robots import robots
from robossl_robots.calibration import calibrate

PANDA = robots.get("panda")


def random_pose(rng, scale=0.3):
    out = np.eye(4)
    out[:3, :3] = Rotation.random(random_state=rng.integers(1000)).as_matrix()
    out[:3, 3] = scale * rng.normal(size=3)
    return out


def configurations(n, seed=1):
    return PANDA.sample(n, torch.Generator().manual_seed(seed)).numpy()


def simulator(base, tool, joint_offset=None):
    offset = np.zeros(7) if joint_offset is None else joint_offset
    return lambda q: base @ PANDA.fk(torch.as_tensor(q + offset)).numpy() @ tool


def test_calibration_recovers_base_and_tool():
    rng = np.random.default_rng(0)
    base, tool = random_pose(rng), random_pose(rng, 0.1)
    sim = simulator(base, tool)
    calibration = calibrate(sim, PANDA, configurations(5))
    np.testing.assert_allclose(calibration.base, base, atol=1e-9)
    np.testing.assert_allclose(calibration.tool, tool, atol=1e-9)
    assert calibration.residual_m < 1e-9 and calibration.residual_deg < 1e-6
    q = configurations(1, seed=9)[0]
    flange = PANDA.fk(torch.as_tensor(q)).numpy()
    np.testing.assert_allclose(calibration.world_pose(flange), sim(q), atol=1e-9)
    np.testing.assert_allclose(calibration.flange_goal(sim(q)), flange, atol=1e-9)


def test_a_known_base_leaves_only_the_tool_to_measure():
    rng = np.random.default_rng(1)
    base, tool = random_pose(rng), random_pose(rng, 0.1)
    calibration = calibrate(simulator(base, tool), PANDA, configurations(4), base=base)
    np.testing.assert_array_equal(calibration.base, base)
    np.testing.assert_allclose(calibration.tool, tool, atol=1e-12)
    # a wrong base is caught by the other configurations, whatever the first one says
    wrong = base @ random_pose(rng, 0.01)
    with pytest.raises(ConfigError, match="does not match the DH panda"):
        calibrate(simulator(base, tool), PANDA, configurations(4), base=wrong)


@pytest.mark.parametrize("known_base", [False, True])
def test_calibration_refuses_a_model_with_other_joint_zeros(known_base):
    offset = np.array([0, 0, 0, 0.05, 0, 0, 0])
    sim = simulator(np.eye(4), np.eye(4), offset)
    base = np.eye(4) if known_base else None
    with pytest.raises(ConfigError, match="joint zeros or link offsets differ") as err:
        calibrate(sim, PANDA, configurations(5), base=base)
    assert "mm" in str(err.value) and "accepted" in str(err.value)
