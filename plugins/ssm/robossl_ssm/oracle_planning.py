"""Planners that judge a plan by the true simulator: oracles that tell which part of the MPC fails.

Eq. 3.28's planner (:mod:`robossl_ssm.mpc`) and the cross-entropy method
(:mod:`robossl_ssm.cem`) judge a plan by the learned model. These two judge it by the simulator
itself, rolled from a copy of the episode's true physics state. They see what the controller
cannot, so they are oracles, diagnostics that are never a result of the method:

- ``latent`` cost (planner ``oracle_dynamics``): the true dynamics, the learned latent cost.
  Every predicted step is rendered and filtered by the model, and eq. 3.28's cost is taken on
  those beliefs. If it reaches the goal where the model-based planners do not, the learned
  dynamics are what fails; if it does not either, the latent cost does not lead to the goal.
- ``joint`` cost (planner ``oracle_joint``): the true dynamics and the evaluator's own task
  cost, ``sum_k ||q_goal - q_k||^2`` on the joint angles: what a planner at this horizon can
  do at best.

Both search with the cross-entropy method, so against the ``cem`` planner on the model the only
change is what judges a plan.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
import torch

from robossl.errors import ConfigError
from robossl_ssm.cem import CrossEntropyMPC, repeat_belief
from robossl_ssm.stepping import Belief

__all__ = ["SimulatorCEM"]


class SimulatorCEM:
    """The cross-entropy method with each plan rolled on a copy of ``env``'s true physics.

    Args:
        env: the episode's dm_control environment (read, never stepped, by the planner).
        cost: ``latent`` (eq. 3.28's cost on the model's beliefs of the rendered frames) or
            ``joint`` (the task cost on the true joint angles).
        q_goal: the goal's joint angles (``joint`` cost).
        joints: the state columns of those angles; each must be the same ``qpos`` entry.
        error: ``error(q_goal, q)``, the evaluator's (wrapped) joint error.
        weighting: the model's weighting flag used to filter the rendered frames.
        dim_u, horizon, u_max, samples, elites, iterations, seed: as
            :class:`~robossl_ssm.cem.CrossEntropyMPC`.
    """

    def __init__(
        self,
        env,
        cost: Literal["latent", "joint"],
        q_goal: np.ndarray,
        joints: Sequence[int],
        error: Callable[[np.ndarray, np.ndarray], np.ndarray],
        weighting,
        dim_u: int,
        horizon: int,
        u_max: float,
        samples: int,
        elites: int,
        iterations: int,
        seed: int = 0,
    ):
        self.cem = CrossEntropyMPC(
            dim_u, horizon, u_max, samples=samples, elites=elites, iterations=iterations, seed=seed
        )
        self.u_max = u_max
        self.env, self.cost, self.q_goal = env, cost, np.asarray(q_goal)
        self.joints, self.error, self.weighting = list(joints), error, weighting
        self.sim = env.physics.copy(share_model=True)
        self.substeps = round(env.control_timestep() / env.physics.timestep())
        spec = env.action_spec()
        self.low, self.high = spec.minimum, spec.maximum
        self._check_joints()

    def _check_joints(self) -> None:
        """The joint cost reads ``qpos`` (no render); it must be the state's joint columns."""
        physics = self.env.physics
        state = np.asarray(self.env.task.get_observation(physics)["state"])[self.joints]
        qpos = physics.data.qpos[self.joints]
        if len(qpos) != len(self.joints) or np.abs(self.error(state, qpos)).max() > 1e-6:
            raise ConfigError(
                f"the oracle planners read the joint angles from qpos{self.joints}, but this "
                "simulator's state columns are not those entries: set `joint_columns` to "
                "qpos columns, or use planner=qp or cem"
            )

    @torch.no_grad()
    def plan(self, model, belief: Belief, goal: torch.Tensor, initial: np.ndarray | None = None):
        """The plan from the environment's current true state; ``belief`` is the model's filter
        of the frames so far (the start of the ``latent`` cost's path)."""
        dtype = belief.mean.dtype
        goal = goal.to(dtype).reshape(-1)
        start = self.env.physics.get_state().copy()
        batch = repeat_belief(belief, self.cem.samples)

        def score(plans: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            if self.cost == "latent":
                return self._latent_cost(model, batch, plans, goal, start)
            joint = torch.as_tensor([self._joint_cost(p.numpy(), start) for p in plans])
            return joint.to(dtype), model.linearize_plan(batch, plans)[2]

        return self.cem.search(score, initial, dtype)

    def _rollout(self, state: np.ndarray, plan: np.ndarray):
        """Each step's physics after applying ``plan`` from ``state`` (the planner's copy)."""
        with self.sim.reset_context():
            self.sim.set_state(state)
        for u in plan:
            self.env.task.before_step(np.clip(u, self.low, self.high), self.sim)
            self.sim.step(self.substeps)
            self.env.task.after_step(self.sim)
            yield self.sim

    def _joint_cost(self, plan: np.ndarray, start: np.ndarray) -> float:
        cost = 0.0
        for sim in self._rollout(start, plan):
            cost += float((self.error(self.q_goal, sim.data.qpos[self.joints]) ** 2).sum())
        return cost

    def _latent_cost(self, model, batch: Belief, plans, goal, start):
        """Eq. 3.28's cost on the beliefs of the frames each plan truly produces."""
        frames = []  # (H, S, 1, h, w)
        for plan in plans.numpy():
            frames.append(
                [
                    torch.as_tensor(self._image(sim), dtype=plans.dtype)[None] / 255.0
                    for sim in self._rollout(start, plan)
                ]
            )
        path, belief = [batch.mean], batch
        for k in range(plans.shape[1]):
            images = torch.stack([f[k] for f in frames])
            belief = model.advance(belief, plans[:, k], images, self.weighting)
            path.append(belief.mean)
        path = torch.stack(path, 1)
        return self.cem.plan_cost(path, plans, goal), path

    def _image(self, sim) -> np.ndarray:
        return np.asarray(self.env.task.get_observation(sim)["image"])

    shift = staticmethod(CrossEntropyMPC.shift)
