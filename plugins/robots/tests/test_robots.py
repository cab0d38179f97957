"""Robot tables, limits, Algorithm 2 and URDF loading."""

import math
from importlib import resources

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_robots import robots


def _asset(name: str) -> str:
    return str(resources.files("robossl_robots") / "data" / name)


def test_the_five_robots_of_the_chapter():
    assert robots.names() == ["kuka", "lwa4d", "lwa4p", "panda", "ur10"]
    dofs = {n: robots.get(n).dof for n in robots.names()}
    assert dofs == {"kuka": 7, "lwa4d": 7, "lwa4p": 6, "panda": 7, "ur10": 6}
    assert robots.get("Franka").name == "panda"
    panda = robots.get("panda")
    assert panda.lower[3].item() == pytest.approx(-3.0718)
    assert panda.upper[5].item() == pytest.approx(3.7525)
    assert torch.equal(robots.get("ur10").upper, torch.full((6,), math.pi, dtype=torch.float64))


def test_unknown_robot_lists_the_names():
    with pytest.raises(ConfigError, match="panda"):
        robots.get("pandaa")


def test_kuka_zero_configuration_is_a_vertical_column():
    T = robots.get("kuka").fk(torch.zeros(7, dtype=torch.float64))
    torch.testing.assert_close(
        T[:3, 3], torch.tensor([0, 0, 0.34 + 0.40 + 0.40 + 0.126], dtype=torch.float64)
    )


def test_sample_stays_inside_limits_and_wrap(panda, generator):
    q = panda.sample(5000, generator)
    assert panda.within_limits(q).all()
    assert (q[:, 5] > math.pi).any()  # joint 6 reaches beyond pi
    wrapped = panda.wrap(torch.remainder(q + math.pi, 2 * math.pi) - math.pi)
    torch.testing.assert_close(wrapped, q)
    assert not panda.within_limits(q + 4.0).all()
    assert panda.within_limits(panda.clamp(q + 4.0)).all()


def test_random_robots_follow_algorithm_2(generator):
    t = robots.random_dh(4000, 7, generator)
    a, d, alpha, theta = t["a"], t["d"], t["alpha"], t["theta"]
    half = math.pi / 2
    assert set(alpha[:, 0].unique().tolist()) == {-half, half}
    assert (alpha[:, -1] == 0).all() and (a[:, 0] == 0).all() and (a[:, -1] == 0).all()
    assert (theta == 0).all()
    mid = slice(1, 6)
    twisted = alpha[:, mid] != 0
    assert ((d[:, mid] > 0) == twisted).all()  # d only on twisted links
    assert ((a[:, mid] != 0) == ~twisted).all()  # a only on parallel links
    assert ((d >= 0) & (d <= 0.5)).all() and ((a >= -0.65) & (a <= 0.65)).all()
    # never three parallel axes in a row
    par = alpha == 0
    assert not (par[:, :-3] & par[:, 1:-2] & par[:, 2:-1]).any()
    assert set(alpha[:, mid].unique().tolist()) == {-half, 0.0, half}


def test_random_is_reproducible_from_seeds():
    a = robots.random(6, np.random.default_rng(3))
    b = robots.random(6, np.random.default_rng(3))
    q = torch.rand(4, 6, dtype=torch.float64)
    torch.testing.assert_close(a.fk(q), b.fk(q))
    assert a.dof == 6 and a.name == "random-6dof"
    torch.testing.assert_close(robots.random(5, 7).fk(q[:, :5]), robots.random(5, 7).fk(q[:, :5]))


def test_urdf_panda_equals_the_dh_panda(panda, generator):
    urdf = robots.from_urdf(_asset("panda_arm.urdf"), "panda_link0", "panda_link8")
    q = panda.sample(200, generator)
    torch.testing.assert_close(urdf.fk(q), panda.fk(q), atol=1e-8, rtol=0)
    torch.testing.assert_close(urdf.lower, panda.lower)
    torch.testing.assert_close(urdf.upper, panda.upper)


def test_urdf_with_y_axes_and_fixed_joints(generator):
    arm = robots.from_urdf(_asset("planar_2link.urdf"), "world", "tool")
    assert arm.dof == 2
    assert arm.upper.tolist() == [2.0, math.pi]  # continuous elbow -> pi
    q = torch.rand(20, 2, generator=generator, dtype=torch.float64) * 3 - 1.5
    T = arm.fk(q)
    x = 0.5 * torch.cos(q[:, 0]) + 0.3 * torch.cos(q[:, 0] + q[:, 1])
    z = 0.1 - 0.5 * torch.sin(q[:, 0]) - 0.3 * torch.sin(q[:, 0] + q[:, 1])
    torch.testing.assert_close(T[:, 0, 3], x)
    torch.testing.assert_close(T[:, 2, 3], z)
    # the graph's joint frames have their z-axis along the URDF axis (+y)
    F = arm.frames(q)
    torch.testing.assert_close(F[:, :2, :3, 2], torch.tensor([0, 1.0, 0]).expand(20, 2, 3).double())


def test_urdf_errors_name_the_argument(tmp_path):
    with pytest.raises(ConfigError, match="path="):
        robots.from_urdf(tmp_path / "missing.urdf", "a", "b")
    with pytest.raises(ConfigError, match="tip_link='nope'"):
        robots.from_urdf(_asset("panda_arm.urdf"), "panda_link0", "nope")
    broken = tmp_path / "broken.urdf"
    broken.write_text("this is not xml")
    with pytest.raises(ConfigError, match="could not parse"):
        robots.from_urdf(broken, "a", "a")
    linkless = tmp_path / "linkless.urdf"
    linkless.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(ConfigError, match="no revolute joint"):
        robots.from_urdf(linkless, "a", "a")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(a=[0, 1], d=[0], alpha=[0, 0]), "d has 1 entries"),
        (dict(a=[], d=[], alpha=[]), "a is empty"),
        (dict(a=[0, float("nan")], d=[0, 0], alpha=[0, 0]), "a contains NaN"),
        (dict(a=[0], d=[0], alpha=[0], convention="craig"), "convention='craig'"),
        (dict(a=[0], d=[0], alpha=[0], lower=[1.0], upper=[0.0]), "lower"),
        (dict(a=[[0, 1]], d=[[0, 1]], alpha=[[0, 1]]), "one-dimensional"),
        (dict(a=["x"], d=[0], alpha=[0]), "sequence of numbers"),
    ],
)
def test_malformed_dh_tables_are_config_errors(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        robots.from_dh(**kwargs)


def test_stack_pads_robots_of_different_dof(generator):
    ur10, kuka = robots.get("ur10"), robots.get("kuka")
    chain, lower, upper, dof = robots.stack([ur10, kuka])
    assert chain.dof == 7 and dof.tolist() == [6, 7]
    q = torch.zeros(2, 7, dtype=torch.float64)
    q[0, :6] = ur10.sample(1, generator)[0]
    q[1] = kuka.sample(1, generator)[0]
    from robossl_robots import kinematics as kin

    T = kin.fk_chain(chain, q)
    torch.testing.assert_close(T[0], ur10.fk(q[0, :6]))
    torch.testing.assert_close(T[1], kuka.fk(q[1]))
    assert upper[0, 6] == 0 and lower[1, 6] == kuka.lower[6]
