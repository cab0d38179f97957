"""Latent MPC of section 3.7 (eq. 3.28) against closed-form and constrained checks."""

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_ssm.mpc import LatentMPC
from robossl_ssm.stepping import Belief
from robossl_ssm.structured import StructuredSSM


class LinearSystem:
    """A fixed linear system exposing the ``linearize_plan`` protocol of the structured model."""

    def __init__(self, A, B):
        self.A, self.B = torch.as_tensor(A), torch.as_tensor(B)
        self.calls = 0

    def linearize_plan(self, belief, plan):
        self.calls += 1
        H = plan.shape[1]
        A = self.A.expand(1, H, *self.A.shape)
        B = self.B.expand(1, H, *self.B.shape)
        return A, B, None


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
    system = LinearSystem(A, B)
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
