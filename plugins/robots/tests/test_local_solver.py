"""Local solver: convergence, limits, seeds, unreachable goals and bad input."""

import math
from importlib import resources

import pytest
import torch

from robossl.errors import ConfigError
from robossl_robots import kinematics as kin
from robossl_robots import local_solver, robots
from robossl_robots.local_solver import solve_local, solve_restarts


def _goals(robot, n, generator, dtype=torch.float64):
    return robot.fk(robot.sample(n, generator)).to(dtype)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_random_seeds_solve_reachable_panda_goals(panda, generator, dtype):
    goals = _goals(panda, 24, generator, dtype)
    sol = solve_local(panda, goals, num_seeds=16, iters=100, generator=generator)
    assert sol.q.shape == (24, 16, 7) and sol.q.dtype == dtype
    ok = (sol.pos_err < 1e-3) & (sol.rot_err < math.radians(1))
    assert ok.any(1).float().mean() >= 0.95
    assert panda.within_limits(sol.q, tol=1e-6).all()
    # reported errors are the errors of the returned q
    pos, rot = kin.pose_error(panda.fk(sol.q.double()), goals.double().unsqueeze(1))
    torch.testing.assert_close(sol.pos_err.double(), pos, atol=1e-5, rtol=0)
    torch.testing.assert_close(sol.rot_err.double(), rot, atol=1e-4, rtol=0)
    assert (sol.converged <= ok).all()


def test_seeds_near_a_solution_converge_fast_and_stay_close(any_robot, generator):
    q_true = any_robot.sample(20, generator)
    goals = any_robot.fk(q_true)
    q0 = any_robot.clamp(
        q_true.unsqueeze(1)
        + 0.05 * torch.randn(20, 4, any_robot.dof, generator=generator, dtype=torch.float64)
    )
    sol = solve_local(any_robot, goals, q0, iters=30)
    assert sol.converged.float().mean() > 0.95
    assert sol.pos_err[sol.converged].max() < 1e-5
    assert (sol.q - q_true.unsqueeze(1)).abs()[sol.converged].max() < 0.5
    assert sol.iterations.float().mean() < 15


def test_stop_any_returns_one_solution_per_goal_for_less_work(panda, generator):
    goals = _goals(panda, 20, generator)
    each = solve_local(panda, goals, num_seeds=8, generator=torch.Generator().manual_seed(1))
    anyone = solve_local(
        panda, goals, num_seeds=8, generator=torch.Generator().manual_seed(1), stop="any"
    )
    assert anyone.converged.any(1).sum() >= each.converged.any(1).sum() - 1
    assert anyone.iterations.sum() < each.iterations.sum()
    three = solve_local(
        panda,
        goals,
        num_seeds=8,
        generator=torch.Generator().manual_seed(1),
        stop="any",
        solutions=3,
    )
    wanted = each.converged.sum(1) >= 3  # goals where three of the eight seeds can converge
    assert (three.converged.sum(1)[wanted] >= 3).all()
    assert anyone.iterations.sum() < three.iterations.sum() < each.iterations.sum()


def test_unreachable_goal_returns_best_effort(panda):
    far = torch.eye(4, dtype=torch.float64).unsqueeze(0).clone()
    far[0, :3, 3] = torch.tensor([3.0, 0.0, 0.5])  # 3 m away, Panda reach < 1 m
    sol = solve_local(panda, far, num_seeds=4, iters=50, generator=torch.Generator().manual_seed(0))
    assert not sol.converged.any()
    assert torch.isfinite(sol.q).all()
    assert sol.pos_err.min() == pytest.approx(3.0 - 0.95, abs=0.15)  # stretched towards it
    assert panda.within_limits(sol.q, tol=1e-9).all()


def test_zero_iterations_returns_the_clamped_seeds(panda, generator):
    goals = _goals(panda, 3, generator)
    q0 = panda.sample(6, generator).view(3, 2, 7) + 10.0
    sol = solve_local(panda, goals, q0, iters=0)
    torch.testing.assert_close(sol.q, panda.clamp(q0))


def test_bad_inputs_name_the_argument(panda, generator):
    goals = _goals(panda, 2, generator)
    with pytest.raises(ConfigError, match="goals must have shape"):
        solve_local(panda, goals[0])
    scaled = goals.clone()
    scaled[1, :3, :3] *= 2
    with pytest.raises(ConfigError, match=r"goals\[1\]"):
        solve_local(panda, scaled)
    nan = goals.clone()
    nan[0, 1, 3] = float("nan")
    with pytest.raises(ConfigError, match="NaN"):
        solve_local(panda, nan)
    with pytest.raises(ConfigError, match="q0 must have shape"):
        solve_local(panda, goals, torch.zeros(2, 3, 6))
    with pytest.raises(ConfigError, match="q0 contains NaN"):
        solve_local(panda, goals, torch.full((2, 3, 7), float("nan")))
    with pytest.raises(ConfigError, match="stop="):
        solve_local(panda, goals, stop="first")
    with pytest.raises(ConfigError, match="Expected Robot"):
        solve_local("panda", goals)


def test_solver_works_for_random_and_urdf_robots(generator):
    robot = robots.random(7, generator)
    goals = _goals(robot, 10, generator)
    sol = solve_local(robot, goals, num_seeds=16, generator=generator)
    assert sol.converged.any(1).float().mean() >= 0.9
    urdf = resources.files("robossl_robots") / "data" / "planar_2link.urdf"
    arm = robots.from_urdf(str(urdf), "world", "tool")
    q = torch.tensor([[0.4, -0.9], [-1.2, 1.5]], dtype=torch.float64)
    sol = solve_local(arm, arm.fk(q), num_seeds=8, generator=generator)
    assert sol.converged.any(1).all()  # a planar goal pose is exactly reachable


@pytest.mark.parametrize("rows", [1, 7, 300])
def test_damped_step_is_the_damped_least_squares_step(rows, generator):
    """The column-wise Cholesky gives J^T (J J^T + lam I)^-1 e to float64 rounding."""
    J = torch.randn(6, 7, rows, generator=generator, dtype=torch.float64)
    e = torch.randn(6, rows, generator=generator, dtype=torch.float64)
    lam = 10 ** (-9 + 9 * torch.rand(rows, generator=generator, dtype=torch.float64))
    Jb = J.permute(2, 0, 1)
    normal = Jb @ Jb.transpose(1, 2) + lam[:, None, None] * torch.eye(6, dtype=torch.float64)
    expected = (Jb.transpose(1, 2) @ torch.linalg.solve(normal, e.T.unsqueeze(-1))).squeeze(-1)
    got = local_solver._damped_step(J, e, lam).T
    torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-10)


def test_restarts_solve_every_goal_and_report_the_returned_q(panda, generator):
    goals = _goals(panda, 40, generator, torch.float32)
    sol = solve_restarts(panda, goals, keep=2, generator=generator)
    assert sol.q.shape == (40, 2, 7) and sol.q.dtype == torch.float32
    assert sol.converged[:, 0].all()
    assert panda.within_limits(sol.q, tol=1e-6).all()
    pos, rot = kin.pose_error(panda.fk(sol.q.double()), goals.double().unsqueeze(1))
    torch.testing.assert_close(sol.pos_err.double(), pos, atol=1e-5, rtol=0)
    cost = sol.pos_err**2 + (0.2 * sol.rot_err) ** 2
    assert (cost.diff(dim=1) >= 0).all()  # lowest cost first


def test_restarts_take_the_given_seeds_first(panda, generator):
    q_true = panda.sample(6, generator)
    goals = panda.fk(q_true)
    near = panda.clamp(q_true + 1e-3).unsqueeze(1)
    sol = solve_restarts(panda, goals, near, generator=generator)
    assert sol.converged.all()
    assert (sol.q[:, 0] - q_true).abs().max() < 1e-2  # the seed's solution, not a random one
    assert sol.iterations.max() <= 8  # random seeds need 10 (median) of the converged
    with pytest.raises(ConfigError, match="keep=2"):
        solve_restarts(panda, goals, near, keep=2)
    with pytest.raises(ConfigError, match="waves"):
        solve_restarts(panda, goals, waves=())
    with pytest.raises(ConfigError, match="solutions=3"):
        solve_restarts(panda, goals, keep=2, solutions=3)


def test_restarts_find_several_solutions_per_goal(panda, generator):
    goals = _goals(panda, 10, generator, torch.float32)
    sol = solve_restarts(panda, goals, keep=6, solutions=4, generator=generator)
    assert sol.q.shape == (10, 6, 7)
    assert sol.converged[:, :4].all()  # converged ones first
    assert (sol.converged.sum(1) >= 4).all()


def test_restarts_cost_less_than_side_by_side_seeds(panda, generator):
    """Waves of few short tries first: fewer solver iterations than 32 seeds at once."""
    goals = _goals(panda, 60, generator, torch.float32)
    calls = []
    original = local_solver.solve_local

    def counted(*args, **kwargs):
        sol = original(*args, **kwargs)
        calls.append(int(sol.iterations.sum()))
        return sol

    local_solver.solve_local = counted
    try:
        restarts = solve_restarts(panda, goals, generator=torch.Generator().manual_seed(3))
    finally:
        local_solver.solve_local = original
    side = solve_local(
        panda, goals, num_seeds=32, generator=torch.Generator().manual_seed(3), stop="any"
    )
    assert restarts.converged[:, 0].float().mean() >= side.converged.any(1).float().mean()
    assert sum(calls) < 0.7 * int(side.iterations.sum())


def test_soa_kinematics_match_the_chain(any_robot, generator):
    """The solver's own FK and Jacobian (signed columns, fused kernels) equal kinematics'."""
    q = any_robot.sample(9, generator)
    T, axes, origins = local_solver._fk_soa(
        local_solver._Links(any_robot, torch.float64), q.T.contiguous()
    )
    torch.testing.assert_close(T, any_robot.fk(q)[:, :3].permute(2, 1, 0), rtol=0, atol=1e-12)
    J = local_solver._jacobian(T, axes, origins, 1.0)
    torch.testing.assert_close(J, any_robot.jacobian(q).permute(1, 2, 0), rtol=0, atol=1e-12)
