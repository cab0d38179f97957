"""Kinematics against closed forms and finite differences."""

import math

import pytest
import torch

from robossl.errors import ConfigError
from robossl_robots import kinematics as kin
from robossl_robots import robots


def test_planar_two_link_matches_closed_form(generator):
    l1, l2 = 0.7, 0.4
    arm = robots.from_dh([l1, l2], [0, 0], [0, 0])
    q = torch.rand(50, 2, generator=generator, dtype=torch.float64) * 6 - 3
    T = arm.fk(q)
    x = l1 * torch.cos(q[:, 0]) + l2 * torch.cos(q[:, 0] + q[:, 1])
    y = l1 * torch.sin(q[:, 0]) + l2 * torch.sin(q[:, 0] + q[:, 1])
    torch.testing.assert_close(T[:, 0, 3], x)
    torch.testing.assert_close(T[:, 1, 3], y)
    torch.testing.assert_close(T[:, 2, 3], torch.zeros_like(x))
    heading = q.sum(-1)
    torch.testing.assert_close(T[:, 0, 0], torch.cos(heading))
    torch.testing.assert_close(T[:, 1, 0], torch.sin(heading))


def test_theta_offsets_shift_the_joint_variable(generator):
    q = torch.rand(10, 2, generator=generator, dtype=torch.float64)
    shifted = robots.from_dh([0.5, 0.3], [0, 0], [0, 0], theta=[0.2, -0.1])
    plain = robots.from_dh([0.5, 0.3], [0, 0], [0, 0])
    torch.testing.assert_close(shifted.fk(q), plain.fk(q + torch.tensor([0.2, -0.1])))


def test_panda_zero_and_ready_pose():
    """Derived by hand from the modified DH table: at q = 0 the arm points up, the flange down."""
    panda = robots.get("panda")
    T0 = panda.fk(torch.zeros(7, dtype=torch.float64))
    expected = torch.tensor(
        [[1.0, 0, 0, 0.088], [0, -1, 0, 0], [0, 0, -1, 0.926], [0, 0, 0, 1]], dtype=torch.float64
    )
    torch.testing.assert_close(T0, expected)
    # ready pose: with q1 = q3 = q5 = 0 the arm is planar (x-z plane); joints 2, 4, 6 turn about
    # +y, -y, -y through the shoulder S, elbow E and wrist W of the q = 0 pose.
    q = torch.tensor(
        [0, -math.pi / 4, 0, -3 * math.pi / 4, 0, math.pi / 2, math.pi / 4], dtype=torch.float64
    )
    T = panda.fk(q)

    def turn(point, centre, beta):  # rotation about +y by beta through centre, in (x, z)
        x, z = point[0] - centre[0], point[1] - centre[1]
        return (
            centre[0] + x * math.cos(beta) + z * math.sin(beta),
            centre[1] - x * math.sin(beta) + z * math.cos(beta),
        )

    S, E, W, F = (0.0, 0.333), (0.0825, 0.649), (0.0, 1.033), (0.088, 0.926)
    F = turn(F, W, -q[5].item())
    W, F = turn(W, E, -q[3].item()), turn(F, E, -q[3].item())
    F = turn(F, S, q[1].item())
    torch.testing.assert_close(
        T[:3, 3], torch.tensor([F[0], 0, F[1]], dtype=torch.float64), atol=1e-12, rtol=0
    )
    assert T[0, 3].item() == pytest.approx(0.30689, abs=1e-5)  # the often quoted (0.307, 0, 0.590)
    assert T[2, 3].item() == pytest.approx(0.59028, abs=1e-5)
    torch.testing.assert_close(
        T[:3, 2], torch.tensor([0, 0, -1.0], dtype=torch.float64), atol=1e-12, rtol=0
    )


def test_frames_end_with_fk_and_lie_on_joint_axes(any_robot, generator):
    q = any_robot.sample(20, generator)
    F = any_robot.frames(q)
    assert F.shape == (20, any_robot.dof + 1, 4, 4)
    torch.testing.assert_close(F[:, -1], any_robot.fk(q))
    # rotating joint k moves nothing on its own axis: frames <= k are unchanged
    for k in range(any_robot.dof):
        q2 = q.clone()
        q2[:, k] += 0.3
        F2 = any_robot.frames(q2)
        torch.testing.assert_close(F2[:, : k + 1, :3, 2:], F[:, : k + 1, :3, 2:])


def test_fk_batches_and_keeps_dtype(panda, generator):
    q = panda.sample(24, generator).reshape(2, 3, 4, 7)
    for dtype in (torch.float32, torch.float64):
        T = panda.fk(q.to(dtype))
        assert T.shape == (2, 3, 4, 4, 4) and T.dtype == dtype
    torch.testing.assert_close(panda.fk(q.float()).double(), panda.fk(q), atol=1e-5, rtol=0)
    torch.testing.assert_close(panda.fk(q)[1, 2, 3], panda.fk(q[1, 2, 3]))


def test_fk_dh_batches_different_robots(generator):
    tables = robots.random_dh(6, 5, generator)
    q = torch.rand(6, 5, generator=generator, dtype=torch.float64)
    T = kin.fk_dh(tables["a"], tables["d"], tables["alpha"], None, q)
    for b in range(6):
        one = robots.from_dh(tables["a"][b], tables["d"][b], tables["alpha"][b])
        torch.testing.assert_close(T[b], one.fk(q[b]))


def test_standard_dh_transform_matches_textbook_matrix():
    a, d, al, th = (torch.tensor(v, dtype=torch.float64) for v in (0.3, 0.2, 0.7, -1.1))
    ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
    expected = torch.tensor(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ],
        dtype=torch.float64,
    )
    torch.testing.assert_close(kin.dh_transform(a, d, al, th, "standard"), expected)
    expected_mod = torch.tensor(
        [
            [ct, -st, 0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0, 0, 0, 1],
        ],
        dtype=torch.float64,
    )
    torch.testing.assert_close(kin.dh_transform(a, d, al, th, "modified"), expected_mod)


@pytest.mark.parametrize("name", ["panda", "ur10", "lwa4p"])
def test_jacobian_matches_finite_differences(name, generator):
    robot = robots.get(name)
    q = robot.sample(5, generator)
    J = robot.jacobian(q)
    T = robot.fk(q)
    eps = 1e-6
    for k in range(robot.dof):
        dq = torch.zeros_like(q)
        dq[:, k] = eps
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        lin = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * eps) @ T[:, :3, :3].transpose(1, 2)
        ang = torch.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], -1)
        torch.testing.assert_close(J[:, :3, k], lin, atol=1e-7, rtol=0)
        torch.testing.assert_close(J[:, 3:, k], ang, atol=1e-7, rtol=0)


def test_se3_log_exp_round_trip_including_near_pi(generator):
    xi = torch.randn(200, 6, generator=generator, dtype=torch.float64)
    axis = torch.nn.functional.normalize(xi[:, 3:], dim=-1)
    angles = torch.cat(
        [
            torch.rand(100, generator=generator, dtype=torch.float64) * 3.1,
            math.pi - torch.logspace(-9, -2, 50, dtype=torch.float64),
            torch.logspace(-9, -3, 50, dtype=torch.float64),
        ]
    )
    xi = torch.cat([xi[:, :3], axis * angles.unsqueeze(-1)], -1)
    T = kin.se3_exp(xi)
    torch.testing.assert_close(kin.se3_exp(kin.se3_log(T)), T, atol=1e-9, rtol=0)
    far = angles < 3.1
    torch.testing.assert_close(kin.se3_log(T)[far], xi[far], atol=1e-7, rtol=0)


def test_pose_error_in_metres_and_radians():
    T = torch.eye(4, dtype=torch.float64)
    goal = kin.se3_exp(torch.tensor([0.0, 0, 0, 0, 0, 0.25], dtype=torch.float64))
    goal[:3, 3] = torch.tensor([0.003, 0.004, 0.0])
    pos, rot = kin.pose_error(T, goal)
    assert pos.item() == pytest.approx(0.005)
    assert rot.item() == pytest.approx(0.25)


def test_bad_inputs_name_the_argument(panda):
    with pytest.raises(ConfigError, match="dof=7"):
        panda.fk(torch.zeros(6))
    bad = torch.eye(4).repeat(3, 1, 1)
    bad[1, :3, :3] *= 1.1
    with pytest.raises(ConfigError, match=r"goals\[1\]"):
        kin.check_poses(bad, "goals")
    nan = torch.eye(4).repeat(2, 1, 1)
    nan[0, 0, 3] = float("nan")
    with pytest.raises(ConfigError, match="NaN"):
        kin.check_poses(nan, "goals")
    mirror = torch.diag(torch.tensor([1.0, 1, -1, 1]))
    with pytest.raises(ConfigError, match="rigid"):
        kin.check_poses(mirror, "goal")
