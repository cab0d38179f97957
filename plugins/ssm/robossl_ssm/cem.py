"""A sampling planner over the same model and cost as eq. 3.28: the cross-entropy method.

Eq. 3.28's iteration (:mod:`robossl_ssm.mpc`) trusts a linearisation of the GRU dynamics around
the current plan. This planner linearises nothing: it draws plans from a Gaussian, rolls each
through the model (the mean latent path :meth:`~robossl_ssm.stepping.BeliefStepping.linearize_plan`
returns), scores eq. 3.28's cost on that path and refits the Gaussian to the lowest-cost plans.
On the same model and cost it separates a failure of the linearised solve from a failure of
the model or of the latent cost: if it reaches the goal where the QP iteration does not, the
solve is what fails.
"""

from __future__ import annotations

import numpy as np
import torch

from robossl.errors import ConfigError
from robossl_ssm.mpc import LatentMPC, PlanResult
from robossl_ssm.stepping import Belief

__all__ = ["CrossEntropyMPC", "repeat_belief"]


class CrossEntropyMPC:
    """The cross-entropy method on eq. 3.28's cost, with the same ``plan`` interface as
    :class:`~robossl_ssm.mpc.LatentMPC`.

    Args:
        dim_u: control size m.
        horizon: prediction horizon T.
        u_max: bound on every control component (samples are clipped to it).
        state_weight, control_weight: ``Q_mpc``, ``R_mpc`` as multiples of I.
        samples: plans drawn per iteration.
        elites: lowest-cost plans the Gaussian is refitted to.
        iterations: refits per step.
        initial_std: the first Gaussian's std, as a fraction of ``u_max``.
        tol: converged when every component's std is below ``tol * u_max``.
        seed: seed of the draws (one planner per episode gives episodes that do not depend on
            each other's order).
    """

    def __init__(
        self,
        dim_u: int,
        horizon: int = 9,
        u_max: float = 1.0,
        state_weight: float = 1.0,
        control_weight: float = 1.0,
        samples: int = 256,
        elites: int = 32,
        iterations: int = 6,
        initial_std: float = 0.5,
        tol: float = 1e-2,
        seed: int = 0,
    ):
        if not 1 <= elites <= samples:
            raise ConfigError(f"cem needs 1 <= elites <= samples, got {elites} and {samples}")
        if horizon < 1 or iterations < 1 or u_max <= 0 or initial_std <= 0:
            raise ConfigError(
                "cem needs horizon >= 1, iterations >= 1, u_max > 0 and initial_std > 0, got "
                f"{horizon}, {iterations}, {u_max}, {initial_std}"
            )
        self.dim_u, self.horizon, self.u_max = dim_u, horizon, u_max
        self.state_weight, self.control_weight = state_weight, control_weight
        self.samples, self.elites, self.iterations = samples, elites, iterations
        self.initial_std, self.tol = initial_std, tol
        self._generator = torch.Generator().manual_seed(seed)

    @torch.no_grad()
    def plan(self, model, belief: Belief, goal: torch.Tensor, initial: np.ndarray | None = None):
        """Plan from ``belief`` (one sequence) toward latent ``goal (n,)``; ``initial`` (e.g.
        the previous plan shifted) is the first Gaussian's mean and is scored too."""
        dtype = belief.mean.dtype
        batch = repeat_belief(belief, self.samples)
        goal = goal.to(dtype).reshape(-1)

        def score(plans: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            path = model.linearize_plan(batch, plans)[2]
            return self.plan_cost(path, plans, goal), path

        return self.search(score, initial, dtype)

    def search(self, score, initial: np.ndarray | None, dtype: torch.dtype) -> PlanResult:
        """The method itself: ``score(plans (S, H, m)) -> (cost (S,), path (S, H+1, n))`` is
        what a plan is judged by (the model's rollout here, the true simulator in
        :mod:`robossl_ssm.oracle_planning`)."""
        mean = torch.zeros(self.horizon, self.dim_u, dtype=dtype)
        if initial is not None:
            mean = torch.as_tensor(np.asarray(initial), dtype=dtype).clone()
        std = torch.full_like(mean, self.initial_std * self.u_max)
        best_cost, best_plan, best_path = float("inf"), mean, None
        converged, it = False, 0
        for it in range(1, self.iterations + 1):  # noqa: B007
            noise = torch.randn(self.samples, *mean.shape, generator=self._generator).to(dtype)
            plans = (mean + std * noise).clamp(-self.u_max, self.u_max)
            plans[0] = mean.clamp(-self.u_max, self.u_max)  # the current mean competes too
            cost, path = score(plans)
            order = torch.argsort(cost)
            if float(cost[order[0]]) < best_cost:
                best_cost = float(cost[order[0]])
                best_plan, best_path = plans[order[0]], path[order[0]]
            elite = plans[order[: self.elites]]
            mean, std = elite.mean(0), elite.std(0, unbiased=False)
            if float(std.max()) < self.tol * self.u_max:
                converged = True
                break
        states = best_path.double().cpu().numpy()
        controls = best_plan.double().cpu().numpy()
        return PlanResult(controls, it, converged, best_cost, states, best_cost)

    def plan_cost(
        self, path: torch.Tensor, plans: torch.Tensor, goal: torch.Tensor
    ) -> torch.Tensor:
        """Eq. 3.28's cost per plan: ``path (S, H+1, n)`` from the belief, ``plans (S, H, m)``."""
        state = ((path[:, 1:] - goal) ** 2).sum((1, 2))
        return self.state_weight * state + self.control_weight * (plans**2).sum((1, 2))

    shift = staticmethod(LatentMPC.shift)


def repeat_belief(belief: Belief, count: int) -> Belief:
    """One belief of a batch of one, as ``count`` identical ones (a plan each)."""
    return Belief(
        belief.mean.expand(count, -1),
        belief.cov.expand(count, -1, -1),
        belief.hidden.expand(count, -1),
    )
