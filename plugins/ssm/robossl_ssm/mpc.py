"""Model predictive control in the latent space of the structured model (section 3.7, eq. 3.28).

    min_u  sum_t (z_{t+1} - z_goal)^T Q_mpc (z_{t+1} - z_goal) + u_t^T R_mpc u_t
    s.t.   z_{t+1} = A_t z_t + B_t u_t,  z_1 = z_init,  |u_t| <= u_max

The local matrices depend on the states through the GRU (eq. 3.12), so the problem is solved as
a sequence of convex QPs: roll the GRU along the current plan to get ``A_t, B_t``, solve the QP
with CVXPY, and repeat until the plan stops changing. The first control is applied, and the
shifted plan warm-starts the next step. The QP is built once with CVXPY parameters (it is DPP),
so each iteration only re-solves.

The QP's solution is optimal for the linearisation, not for the model: far from the current
plan the local matrices change and the promised cost is not delivered. So each QP step is
taken only as far as the full model confirms it (a backtracking line search on eq. 3.28's cost
of the model's own rollout, ``line_search``); when no step along the QP's direction lowers that
cost the planner stops there and reports the plan as stalled, not converged.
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
    """A solved plan: ``controls (H, m)``, iterations used, whether it converged, ``cost`` (the
    last QP's optimum, what the linearisation promises), ``states (H+1, n)`` (the latent path
    that linearisation predicts), ``model_cost``, eq. 3.28's cost of the plan on the model's
    own rollout (what the model expects it to deliver; NaN where not measured), and
    ``stalled``: the line search found no step along the last QP's direction that lowers
    ``model_cost`` (the iteration stopped there without converging)."""

    controls: np.ndarray
    iterations: int
    converged: bool
    cost: float
    states: np.ndarray
    model_cost: float = float("nan")
    stalled: bool = False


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
        line_search: take each QP step only as far as it lowers the model's rollout cost
            (halving the step up to ``max_halvings`` times); False (the default, the
            dissertation's iteration) applies the QP's plan whole.
        max_halvings: backtracking steps of the line search.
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
        line_search: bool = False,
        max_halvings: int = 4,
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
        self.state_weight, self.control_weight = state_weight, control_weight
        self.line_search, self.max_halvings = line_search, max_halvings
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
        goal_np = goal.double().cpu().numpy().reshape(-1)
        self._z0.value = belief.mean[0].double().cpu().numpy()
        self._goal.value = goal_np
        A, B, path = self._linearize(model, belief, plan)
        current = self._rollout_cost(path, plan, goal_np)
        converged, stalled, it = False, False, 0
        for it in range(1, self.max_iters + 1):  # noqa: B007
            for t in range(self.horizon):
                self._A[t].value = A[t]
                self._B[t].value = B[t]
            self._problem.solve(warm_start=True)
            if self._u.value is None:  # solver failure: keep the last feasible plan
                break
            proposal, states = np.asarray(self._u.value), np.asarray(self._z.value)
            if float(np.abs(proposal - plan).max()) < self.tol:  # the QP agrees with the plan
                converged = True
                break
            step = self._accepted_step(model, belief, plan, proposal, goal_np, current)
            if step is None:  # no step along the QP's direction lowers the model's cost
                stalled = True
                break
            plan, (A, B, path), current = step
        value = float(self._problem.value or np.nan)
        return PlanResult(plan, it, converged, value, states, current, stalled)

    def _accepted_step(self, model, belief, plan, proposal, goal, current):
        """The plan after moving toward the QP's ``proposal``: the whole way without the line
        search, else the longest of 1, 1/2, 1/4, ... that lowers the model's rollout cost
        (None: none does). Returns the plan, its linearisation and its cost."""
        scales = [1.0] if not self.line_search else [0.5**k for k in range(self.max_halvings + 1)]
        for scale in scales:
            candidate = plan + scale * (proposal - plan)
            linearized = self._linearize(model, belief, candidate)
            cost = self._rollout_cost(linearized[2], candidate, goal)
            if not self.line_search or cost < current or np.isnan(current):
                return candidate, linearized, cost
        return None

    @staticmethod
    def _linearize(model, belief, plan: np.ndarray):
        """``A (H, n, n)``, ``B (H, n, m)`` along ``plan`` and the model's path ``(H+1, n)``
        (None where the model gives no path)."""
        tensor = torch.as_tensor(plan, dtype=belief.mean.dtype)[None]
        A, B, z = model.linearize_plan(belief, tensor)
        path = None if z is None else z[0].double().cpu().numpy()
        return A[0].double().cpu().numpy(), B[0].double().cpu().numpy(), path

    def _rollout_cost(self, path: np.ndarray | None, plan: np.ndarray, goal: np.ndarray) -> float:
        """Eq. 3.28's cost of ``plan`` on the model's own latent path (NaN without one)."""
        if path is None:
            return float("nan")
        state = self.state_weight * float(((path[1:] - goal) ** 2).sum())
        return state + self.control_weight * float((plan**2).sum())

    @staticmethod
    def shift(plan: np.ndarray) -> np.ndarray:
        """The warm start of the next step: drop the applied control, repeat the last."""
        return np.concatenate([plan[1:], plan[-1:]], 0)
