"""Model predictive control in the latent space of the structured model (section 3.7, eq. 3.28).

    min_u  sum_t (z_{t+1} - z_goal)^T Q_mpc (z_{t+1} - z_goal) + u_t^T R_mpc u_t
    s.t.   z_{t+1} = A_t z_t + B_t u_t,  z_1 = z_init,  |u_t| <= u_max

The local matrices depend on the states through the GRU (eq. 3.12), so the problem is solved as
a sequence of convex QPs: roll the GRU along the previous plan to get ``A_t, B_t``, solve the QP
with CVXPY, and repeat until the plan stops changing. The first control is applied, and the
shifted plan warm-starts the next step. The QP is built once with CVXPY parameters (it is DPP),
so each iteration only re-solves.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import torch

from robossl.errors import ConfigError

__all__ = ["LatentMPC", "PlanResult"]


@dataclass(frozen=True)
class PlanResult:
    """A solved plan: ``controls (H, m)``, iterations used, whether it converged, cost, and
    ``states (H+1, n)``, the latent path the last QP's linearisation predicts for it."""

    controls: np.ndarray
    iterations: int
    converged: bool
    cost: float
    states: np.ndarray


class LatentMPC:
    """Iterated convex MPC on a model with ``linearize_plan(belief, plan)``.

    Args:
        dim_z: latent size n.
        dim_u: control size m.
        horizon: prediction horizon T (9 in section 3.9.2).
        u_max: bound on every control component.
        state_weight: ``Q_mpc = state_weight * I`` (I in the dissertation).
        control_weight: ``R_mpc = control_weight * I`` (I).
        max_iters: linearise-and-solve iterations per step.
        tol: convergence threshold on the largest change of any control.
    """

    def __init__(
        self,
        dim_z: int,
        dim_u: int,
        horizon: int = 9,
        u_max: float = 1.0,
        state_weight: float = 1.0,
        control_weight: float = 1.0,
        max_iters: int = 10,
        tol: float = 1e-3,
    ):
        if horizon < 1 or max_iters < 1:
            raise ConfigError(f"mpc horizon and max_iters must be >= 1, got {horizon}, {max_iters}")
        if u_max <= 0 or state_weight < 0 or control_weight <= 0:
            raise ConfigError(
                "mpc needs u_max > 0, state_weight >= 0 and control_weight > 0 (R_mpc positive "
                f"definite), got {u_max}, {state_weight}, {control_weight}"
            )
        self.horizon, self.dim_u, self.max_iters, self.tol = horizon, dim_u, max_iters, tol
        self.u_max = u_max
        self._A = [cp.Parameter((dim_z, dim_z)) for _ in range(horizon)]
        self._B = [cp.Parameter((dim_z, dim_u)) for _ in range(horizon)]
        self._z0, self._goal = cp.Parameter(dim_z), cp.Parameter(dim_z)
        self._u = cp.Variable((horizon, dim_u))
        self._z = z = cp.Variable((horizon + 1, dim_z))
        cons = [z[0] == self._z0, cp.abs(self._u) <= u_max]
        cost = 0
        for t in range(horizon):
            cons.append(z[t + 1] == self._A[t] @ z[t] + self._B[t] @ self._u[t])
            cost += state_weight * cp.sum_squares(z[t + 1] - self._goal)
            cost += control_weight * cp.sum_squares(self._u[t])
        self._problem = cp.Problem(cp.Minimize(cost), cons)

    def plan(self, model, belief, goal: torch.Tensor, initial: np.ndarray | None = None):
        """Solve eq. 3.28 from ``belief`` (one sequence) toward latent ``goal (n,)``.

        Args:
            model: a :class:`~robossl_ssm.structured.StructuredSSM` (or anything with
                ``linearize_plan``).
            belief: its filter state for a batch of one.
            goal: goal latent state.
            initial: warm start ``(H, m)`` (e.g. the previous plan shifted); zeros if None.

        Returns:
            A :class:`PlanResult`; ``controls[0]`` is the control to apply.
        """
        plan = np.zeros((self.horizon, self.dim_u)) if initial is None else np.array(initial)
        states = np.full((self.horizon + 1, self._z.shape[1]), np.nan)
        self._z0.value = belief.mean[0].double().cpu().numpy()
        self._goal.value = goal.double().cpu().numpy().reshape(-1)
        converged, it = False, 0
        for it in range(1, self.max_iters + 1):  # noqa: B007
            tensor = torch.as_tensor(plan, dtype=belief.mean.dtype)[None]
            A, B, _ = model.linearize_plan(belief, tensor)
            for t in range(self.horizon):
                self._A[t].value = A[0, t].double().cpu().numpy()
                self._B[t].value = B[0, t].double().cpu().numpy()
            self._problem.solve(warm_start=True)
            if self._u.value is None:  # solver failure: keep the last feasible plan
                break
            new, states = np.asarray(self._u.value), np.asarray(self._z.value)
            change = float(np.abs(new - plan).max())
            plan = new
            if change < self.tol:
                converged = True
                break
        return PlanResult(plan, it, converged, float(self._problem.value or np.nan), states)

    @staticmethod
    def shift(plan: np.ndarray) -> np.ndarray:
        """The warm start of the next step: drop the applied control, repeat the last."""
        return np.concatenate([plan[1:], plan[-1:]], 0)
