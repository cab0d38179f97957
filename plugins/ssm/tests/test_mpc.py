"""Latent MPC of section 3.7 (eq. 3.28) against closed-form and constrained checks."""

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_ssm.cem import CrossEntropyMPC
from robossl_ssm.mpc import LatentMPC
from robossl_ssm.stepping import Belief
from robossl_ssm.structured import StructuredSSM


class LinearSystem:
    """A fixed linear system exposing the ``linearize_plan`` protocol of the structured model
    (batched like it: one belief and one plan per row)."""

    def __init__(self, A, B, path=True):
        self.A, self.B = torch.as_tensor(A), torch.as_tensor(B)
        self.path, self.calls = path, 0

    def linearize_plan(self, belief, plan):
        self.calls += 1
        N, H = plan.shape[:2]
        A = self.A.expand(N, H, *self.A.shape)
        B = self.B.expand(N, H, *self.B.shape)
        if not self.path:
            return A, B, None
        z, zs = belief.mean, [belief.mean]
        for t in range(H):
            z = z @ self.A.T + plan[:, t].to(z) @ self.B.T
            zs.append(z)
        return A, B, torch.stack(zs, 1)


class SaturatingSystem:
    """``z_{t+1} = z_t + u_t / (1 + (u_t / s)^2)``: its local ``B`` shrinks as ``|u|`` grows, so
    a QP solved on the matrices of one plan overshoots on the next."""

    def __init__(self, s=0.5):
        self.s = s

    def linearize_plan(self, belief, plan):
        N, H = plan.shape[:2]
        z, zs, Bs = belief.mean, [belief.mean], []
        for t in range(H):
            b = 1.0 / (1 + (plan[:, t] / self.s) ** 2)
            Bs.append(torch.diag_embed(b))
            z = z + b * plan[:, t]
            zs.append(z)
        A = torch.eye(z.shape[-1], dtype=z.dtype).expand(N, H, -1, -1)
        return A, torch.stack(Bs, 1), torch.stack(zs, 1)


def _closed_form(A, B, z0, goal, H):
    """Unconstrained minimiser of sum ||z_{t+1} - g||^2 + ||u_t||^2 by stacking the dynamics."""
    n, m = B.shape
    S = np.zeros((H * n, n))
    M = np.zeros((H * n, H * m))
    for t in range(H):
        S[t * n : (t + 1) * n] = np.linalg.matrix_power(A, t + 1)
        for j in range(t + 1):
            M[t * n : (t + 1) * n, j * m : (j + 1) * m] = np.linalg.matrix_power(A, t - j) @ B
    target = np.tile(goal, H) - S @ z0
    u = np.linalg.solve(M.T @ M + np.eye(H * m), M.T @ target)
    return u.reshape(H, m)


def _belief(z0):
    z = torch.as_tensor(z0, dtype=torch.float64)[None]
    return Belief(z, torch.eye(len(z0), dtype=torch.float64)[None], torch.zeros(1, 1))


def test_unconstrained_plan_matches_closed_form():
    A = np.array([[1.0, 0.1], [0.0, 0.95]])
    B = np.array([[0.0], [0.1]])
    z0, goal = np.array([1.0, -0.5]), np.array([0.2, 0.3])
    system = LinearSystem(A, B, path=False)
    mpc = LatentMPC(2, 1, horizon=6, u_max=1e3)
    result = mpc.plan(system, _belief(z0), torch.as_tensor(goal))
    np.testing.assert_allclose(result.controls, _closed_form(A, B, z0, goal, 6), atol=1e-4)
    # constant matrices: the second linearisation reproduces the first plan
    assert result.converged and result.iterations == 2 and system.calls == 2
    # the QP's predicted path is the linear system's response to the plan
    z = z0
    for t in range(6):
        z = A @ z + B @ result.controls[t]
        np.testing.assert_allclose(result.states[t + 1], z, atol=1e-4)


def test_control_bounds_hold_and_bind():
    A, B = np.eye(2), np.array([[1.0], [0.5]])
    mpc = LatentMPC(2, 1, horizon=4, u_max=0.2)
    result = mpc.plan(LinearSystem(A, B), _belief([0.0, 0.0]), torch.tensor([10.0, 5.0]))
    assert np.all(np.abs(result.controls) <= 0.2 + 1e-6)
    assert np.isclose(np.abs(result.controls).max(), 0.2, atol=1e-4)


def test_plans_on_the_structured_model_and_shift_warm_starts():
    torch.manual_seed(0)
    model = StructuredSSM(action_dim=1, dim_a=2, dim_z=3, num_bases=3, hidden_size=8).eval()
    images, actions = torch.rand(1, 3, 1, 64, 64), torch.zeros(1, 2, 1)
    belief = model.start_belief(images, actions, heteroscedastic=False)
    mpc = LatentMPC(3, 1, horizon=5, u_max=1.0, max_iters=8, tol=1e-4)
    result = mpc.plan(model, belief, torch.ones(3))
    assert result.controls.shape == (5, 1) and np.all(np.abs(result.controls) <= 1 + 1e-6)
    assert np.isfinite(result.cost)
    shifted = LatentMPC.shift(result.controls)
    np.testing.assert_allclose(shifted[:-1], result.controls[1:])


def test_bad_settings_raise():
    with pytest.raises(ConfigError, match="horizon"):
        LatentMPC(2, 1, horizon=0)
    with pytest.raises(ConfigError, match="positive"):
        LatentMPC(2, 1, control_weight=0.0)


def _closed_loop(planner, system, z0, goal, steps):
    """Apply each step's first control to the true linear system; the final distance to goal."""
    z, plan = torch.as_tensor(z0, dtype=torch.float64), None
    for _ in range(steps):
        result = planner.plan(system, _belief(z.numpy()), torch.as_tensor(goal), plan)
        u = torch.as_tensor(result.controls[0])
        z = system.A @ z + system.B @ u
        plan = planner.shift(result.controls)
    return float(torch.linalg.norm(z - torch.as_tensor(goal)))


@pytest.mark.parametrize("planner", ["qp", "cem"])
def test_closed_loop_mpc_reaches_the_goal_of_a_known_linear_system(planner):
    """Where eq. 3.28's model is exact, either planner drives the system to a reachable goal
    under a binding bound (u = 0 would leave it 1.3 from the goal)."""
    A = np.array([[1.0, 0.5], [0.0, 1.0]])  # position and velocity, 0.5 s steps
    B = np.array([[0.125], [0.5]])
    z0, goal = np.array([1.0, 0.0]), np.array([-0.3, 0.0])
    made = {
        "qp": lambda: LatentMPC(2, 1, horizon=9, u_max=0.5, state_weight=10.0),
        "cem": lambda: CrossEntropyMPC(1, horizon=9, u_max=0.5, state_weight=10.0, seed=3),
    }[planner]()
    assert _closed_loop(made, LinearSystem(A, B), z0, goal, steps=24) < 0.05


def test_the_qp_iteration_reports_convergence_and_its_costs():
    A, B = np.eye(2), np.array([[1.0], [0.5]])
    result = LatentMPC(2, 1, horizon=4, u_max=2.0).plan(
        LinearSystem(A, B), _belief([0.0, 0.0]), torch.tensor([1.0, 0.5])
    )
    assert result.converged and not result.stalled
    # on an exact linearisation the QP's promise is what the model delivers
    assert np.isclose(result.cost, result.model_cost, rtol=1e-4)


def test_the_line_search_lowers_the_models_cost_where_the_plain_iteration_overshoots():
    goal, system = torch.tensor([2.0]), SaturatingSystem(s=0.5)
    searched, plain = (
        LatentMPC(1, 1, horizon=5, u_max=3.0, max_iters=10, line_search=flag).plan(
            system, _belief([0.0]), goal
        )
        for flag in (True, False)
    )
    zero_cost = 5 * 2.0**2  # the cost of u = 0
    assert searched.model_cost < plain.model_cost < zero_cost
    # the plain iteration never settles; the searched one stops where no step helps
    assert not plain.converged and plain.iterations == 10
    assert searched.iterations < 10 and (searched.converged or searched.stalled)


def test_cem_matches_the_qp_optimum_of_a_linear_system_and_repeats_with_its_seed():
    A, B = np.array([[1.0, 0.1], [0.0, 0.95]]), np.array([[0.0], [0.1]])
    z0, goal = [1.0, -0.5], torch.tensor([0.2, 0.3])
    qp = LatentMPC(2, 1, horizon=6, u_max=2.0).plan(LinearSystem(A, B), _belief(z0), goal)
    runs = [
        CrossEntropyMPC(1, horizon=6, u_max=2.0, samples=512, iterations=10, seed=1).plan(
            LinearSystem(A, B), _belief(z0), goal
        )
        for _ in range(2)
    ]
    assert runs[0].model_cost <= qp.model_cost * 1.02
    np.testing.assert_array_equal(runs[0].controls, runs[1].controls)
    assert np.all(np.abs(runs[0].controls) <= 2.0)


def test_cem_plans_on_the_structured_model():
    torch.manual_seed(0)
    model = StructuredSSM(action_dim=1, dim_a=2, dim_z=3, num_bases=3, hidden_size=8).eval()
    belief = model.start_belief(torch.rand(1, 3, 1, 64, 64), torch.zeros(1, 2, 1), False)
    result = CrossEntropyMPC(1, horizon=5, samples=16, elites=4, iterations=2).plan(
        model, belief, torch.ones(3)
    )
    assert result.controls.shape == (5, 1) and result.states.shape == (6, 3)
    assert np.isfinite(result.model_cost) and np.all(np.abs(result.controls) <= 1.0)
