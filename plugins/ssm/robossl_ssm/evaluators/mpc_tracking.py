"""Latent MPC tracking under occlusions (section 3.9.2 "Control Experiments", Figs. 3.10-3.11).

Each trial starts the simulator from its own initial state, filters ``T_i`` initial frames, and
then runs the iterated convex MPC of :mod:`robossl_ssm.mpc` for ``K = 24`` steps toward the
latent state of a goal image. Two occlusion protocols:

- Fig. 3.10: occlusions appear ``N_o`` times for ``D`` consecutive frames each, at uniformly
  drawn steps (setting ``No<N_o>_D<D>``).
- Fig. 3.11: ``alternate: [c, o]`` alternates ``c`` unobstructed and ``o`` obstructed frames
  for the whole episode (setting ``alt<c>_<o>``; the dissertation's is ``[2, 2]``). Its joint
  space trajectories are drawn per trial in ``alternating.png``.

The cost is the cumulative squared error of the simulator's joint angles,
``sum_k ||q_goal - q_k||^2`` (angles wrapped). With and without heteroscedastic weighting run
under the same seeds, so both see identical starts and occlusions.

Beside the cost, every episode records why a weighting helps or not:

- ``final_error``: ``||q_goal - q_K||`` at the last step (does the controller reach the goal).
- ``tail_error``: the mean ``||q_goal - q_k||`` over the last third of the steps (does it stay).
- ``cost_joint<j>``: the cost's share of each joint column ``j`` (they sum to the cost).
- ``latent_dev``: the mean distance between the belief and a shadow filter that is fed the
  same controls but the clean frames, over the steps from the first occlusion on (how much the
  occlusions corrupt the state estimate; 0 without occlusions).
- ``alpha_occluded`` / ``alpha_clean``: the mean eq. 3.20 weight the model gives the occluded
  and the clean frames of the loop (what the heteroscedastic filter does with them).
- ``goal_dist_start`` / ``goal_dist_end``: ``||z - z_goal||`` of the belief before the first
  and after the last step (does the controller reach its own, latent, goal).
- ``saturation``: the share of applied control components at the bound.
- ``beats_zero`` (per setting): the share of episodes that cost less than ``u = 0`` from the
  same trial.
- ``planned_goal_dist``: ``||z - z_goal||`` at the end of each step's plan, as the model
  predicts it (what the planner believes it achieves; against ``goal_dist_end``, what it got).
  ``qp_goal_dist`` is the same as the last QP's linearisation predicts it (the two differ
  when the linearise-and-solve iteration has not settled; ``converged`` is the share of steps
  where it did), ``drift_goal_dist`` the same under ``u = 0`` (where the model drifts on its
  own: the velocity reacher's true dynamics stand still).
  ``stalled`` is the share of steps where the line search (``line_search``) found no QP step
  that lowers the model's own rollout cost.
- ``model_se`` / ``static_se``: the model's open-loop prediction error over the MPC horizon,
  in the image space the goal lives in. From each step's belief the model is rolled ``T``
  steps with the controls actually applied and decoded; ``model_se`` is the mean squared error
  (summed over pixels) against the clean frames that came, ``static_se`` that of the
  no-motion guess (the current clean frame held). ``model_se >= static_se`` means the model
  does not know what the controls do, so no planner on it can steer.

and each trial gets a ``zero_control`` reference: the cost of applying ``u = 0`` throughout.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Literal

import numpy as np
import torch
from annotated_types import MinLen

from robossl.errors import ConfigError
from robossl.evaluation import Needs, generator, model_state, progress, rng
from robossl.validation import (
    FiniteFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    Probability,
)
from robossl_ssm.cem import CrossEntropyMPC
from robossl_ssm.corruptions import corrupt
from robossl_ssm.evaluators.mpc_protocols import Protocol, alternating_steps
from robossl_ssm.evaluators.mpc_report import MPCReport, finite_mean
from robossl_ssm.latent import WEIGHTINGS, Weighting
from robossl_ssm.lgssm import matvec
from robossl_ssm.mpc import LatentMPC
from robossl_ssm.oracle_planning import SimulatorCEM
from robossl_ssm.structured import StructuredSSM

__all__ = ["MPCTracking", "goal_latent"]

DEFAULT_SETTINGS = ((1, 1), (1, 3), (2, 1), (2, 3), (3, 1), (3, 3))


def goal_latent(model, goal_image: torch.Tensor, frames: int, flag) -> torch.Tensor:
    """The goal latent of eq. 3.28: ``frames`` still copies of ``goal_image`` (C, H, W), no
    controls, filtered and smoothed; the last smoothed mean."""
    images = goal_image[None, None].expand(1, frames, *goal_image.shape)
    zeros = torch.zeros(1, frames, model.action_dim)
    return model.infer(images, zeros, flag).result.smoothed_mean[0, -1]


class MPCTracking:
    """Latent MPC tracking cost on the simulator, with and without the weighting (Figs 3.10-3.11).

    Args:
        steps: control steps K per episode (24).
        horizon: MPC horizon T (9).
        settings: ``[N_o, D]`` occlusion settings (count, duration) of Fig. 3.10.
        alternate: ``[clean, obstructed]``: add Fig. 3.11's setting, which alternates that many
            unobstructed and obstructed frames (``[2, 2]``); None: not run.
        trials: initial states (six in the dissertation).
        repeats: occlusion draws per trial and setting (five).
        initial_frames: ``T_i`` frames filtered before control starts.
        goal_frames: ``T_g`` copies of the goal image filtered for the goal latent.
        goal_qpos: joint positions of the goal (set in the simulator's physics, then rendered);
            None takes the initial state of an episode seeded ``goal_seed``.
        goal_seed: seed of the goal episode.
        joint_columns: state columns holding joint angles (pendulum: [0]).
        wrap_angles: wrap angle differences to (-pi, pi].
        occlusion_level: area fraction of each occluding box.
        u_max: control bound (None: the simulator's action spec).
        max_iters, tol: MPC linearise-and-solve iterations and tolerance.
        line_search: take each of eq. 3.28's QP steps only as far as it lowers the model's
            rollout cost (:class:`~robossl_ssm.mpc.LatentMPC`); off: the plain iteration.
        planner: ``qp``, eq. 3.28's iterated convex MPC; ``cem``, the cross-entropy method on
            the same model and cost (:mod:`robossl_ssm.cem`: no linearisation); or one of two
            oracles that roll each plan on the true simulator
            (:mod:`robossl_ssm.oracle_planning`, diagnostics, never the method's result):
            ``oracle_dynamics`` (true dynamics, the learned latent cost) and ``oracle_joint``
            (true dynamics, the true joint-space cost).
        cem_samples: plans the cross-entropy method (and the oracles) draw per refit.
        weightings: which weightings to compare (both by default).
    """

    needs = Needs(model=StructuredSSM, simulator=True)
    caption = (
        "Latent MPC swinging the real simulator to a goal image with obstructed frames, each "
        "weighting beside doing nothing (u = 0), cost summed over steps (Figs. 3.10, 3.11)."
    )
    headline = {
        "heteroscedastic/cost": "mean tracking cost with the weighting (lower is better)",
        "homoscedastic/cost": "the same without it",
        "zero_control/cost": "baseline: no control at all",
        "*/beats_zero": "share of episodes cheaper than no control",
    }

    def __init__(
        self,
        steps: PositiveInt = 24,
        horizon: PositiveInt = 9,
        settings: Sequence[tuple[NonNegativeInt, NonNegativeInt]] = DEFAULT_SETTINGS,
        alternate: tuple[PositiveInt, PositiveInt] | None = None,
        trials: PositiveInt = 6,
        repeats: PositiveInt = 5,
        initial_frames: PositiveInt = 4,
        goal_frames: PositiveInt = 4,
        goal_qpos: Sequence[FiniteFloat] | None = None,
        goal_seed: NonNegativeInt = 12345,
        joint_columns: Sequence[NonNegativeInt] = (0,),
        wrap_angles: bool = True,
        occlusion_level: Probability = 0.35,
        u_max: PositiveFloat | None = None,
        max_iters: PositiveInt = 10,
        tol: PositiveFloat = 1e-3,
        line_search: bool = False,
        planner: Literal["qp", "cem", "oracle_dynamics", "oracle_joint"] = "qp",
        cem_samples: PositiveInt = 256,
        weightings: Annotated[Sequence[Weighting], MinLen(1)] = (
            "heteroscedastic",
            "homoscedastic",
        ),
    ):
        pairs = [tuple(int(v) for v in s) for s in settings]
        if any(duration > steps for _, duration in pairs):
            raise ConfigError(
                f"mpc settings {settings}: an occlusion of duration D needs D <= steps={steps}"
            )
        self.protocols = [Protocol(f"No{c}_D{d}", c, d) for c, d in pairs]
        if alternate is not None:
            clean, obstructed = (int(v) for v in alternate)
            count = len(alternating_steps(clean, obstructed, steps))
            self.protocols.append(
                Protocol(
                    f"alt{clean}_{obstructed}",
                    -(-count // obstructed),
                    obstructed,
                    (clean, obstructed),
                )
            )
        if not self.protocols:
            raise ConfigError("mpc needs at least one of `settings` and `alternate`")
        self.weightings = [(w, WEIGHTINGS[w]) for w in weightings]
        self.steps, self.horizon, self.trials, self.repeats = steps, horizon, trials, repeats
        self.initial_frames, self.goal_frames = initial_frames, goal_frames
        self.goal_qpos, self.goal_seed = goal_qpos, goal_seed
        self.joints, self.wrap = list(joint_columns), wrap_angles
        self.level, self.u_max, self.max_iters, self.tol = occlusion_level, u_max, max_iters, tol
        self.line_search, self.planner, self.cem_samples = line_search, planner, cem_samples
        # every table row names its planner, and an oracle as one
        oracle = " (oracle: the true simulator)" if planner.startswith("oracle") else ""
        self.planner_label = f"{planner}{oracle}"

    # ----------------------------------------------------------------- the experiment
    def __call__(self, ctx) -> dict[str, float]:
        """Run every trial x setting x repeat with each weighting; tabulate the costs.

        The controller runs on the CPU (CVXPY solves there); the shared model is moved back
        afterwards.
        """
        for label, _ in self.weightings:
            ctx.model.check_weighting(label)
        with model_state(ctx.model, device="cpu") as model:
            return self._run(ctx, model)

    def _run(self, ctx, model: StructuredSSM) -> dict[str, float]:
        env = ctx.simulator(random_state=self.goal_seed)
        spec = env.action_spec()
        u_max = self.u_max or float(
            np.min(np.abs(np.concatenate([spec.minimum.ravel(), spec.maximum.ravel()])))
        )
        goal_image, q_goal = self._goal(env)
        rows, traces = [], {}
        total = len(self.weightings) * self.trials * len(self.protocols) * self.repeats
        with progress(ctx, total, "episodes") as advance:
            for label, flag in self.weightings:
                goal_z = goal_latent(model, goal_image, self.goal_frames, flag)
                for trial in range(self.trials):
                    for protocol in self.protocols:
                        for rep in range(self.repeats):
                            # one stream per episode, shared by the weightings: identical occlusions
                            stream = f"trial{trial}/{protocol.name}/repeat{rep}"
                            occluded = protocol.occluded(self.steps, rng(ctx, stream))
                            boxes = generator(ctx, stream)
                            cost, trace, diag = self._episode(
                                ctx, model, u_max, goal_z, q_goal, trial, occluded, flag, boxes
                            )
                            rows.append(
                                {
                                    "weighting": label,
                                    "planner": self.planner_label,
                                    "setting": protocol.name,
                                    "trial": trial,
                                    "count": protocol.count,
                                    "duration": protocol.duration,
                                    "repeat": rep,
                                    "cost": cost,
                                    **diag,
                                }
                            )
                            if rep == 0:
                                traces[(label, protocol.name, trial)] = (trace, sorted(occluded))
                            advance(1)
        m = model.action_dim
        zero = [self._zero_control_cost(ctx, q_goal, trial, m) for trial in range(self.trials)]
        report = MPCReport(
            self.weightings, self.protocols, self.joints, self.trials, self.planner_label
        )
        return report.write(ctx, rows, traces, q_goal, zero)

    def _goal(self, env) -> tuple[torch.Tensor, np.ndarray]:
        ts = env.reset()
        obs = ts.observation
        if self.goal_qpos is not None:
            physics = getattr(env, "physics", None)
            if physics is None:
                raise ConfigError("mpc goal_qpos needs a simulator that exposes its physics")
            with physics.reset_context():
                physics.data.qpos[: len(self.goal_qpos)] = np.asarray(self.goal_qpos)
                physics.data.qvel[:] = 0.0
            obs = env.task.get_observation(physics)
        image = torch.as_tensor(np.asarray(obs["image"]), dtype=torch.float32) / 255.0
        return image[None], np.asarray(obs["state"])[self.joints]

    def _planner(self, model, u_max: float, env, q_goal, flag):
        """A fresh planner per episode: a solver's warm start must not carry over from the
        previous episode, or an episode (and the with/without pairing) depends on its order."""
        if self.planner == "qp":
            return LatentMPC(
                model.dim_z,
                model.action_dim,
                self.horizon,
                u_max,
                max_iters=self.max_iters,
                tol=self.tol,
                line_search=self.line_search,
            )
        sizes = dict(
            samples=self.cem_samples,
            elites=max(1, self.cem_samples // 8),
            iterations=self.max_iters,
        )
        if self.planner == "cem":
            return CrossEntropyMPC(model.action_dim, self.horizon, u_max, **sizes)
        cost = "latent" if self.planner == "oracle_dynamics" else "joint"
        return SimulatorCEM(
            env,
            cost,
            q_goal,
            self.joints,
            self._error,
            flag,
            model.action_dim,
            self.horizon,
            u_max,
            **sizes,
        )

    def _episode(self, ctx, model, u_max, goal_z, q_goal, trial, occluded, flag, gen):
        """One closed-loop episode; returns its cost, joint trace and diagnostics.

        ``gen`` places the occluding boxes.
        """
        m = model.action_dim
        env, frames = self._start_trial(ctx, trial, m)
        mpc = self._planner(model, u_max, env, q_goal, flag)
        belief = model.start_belief(
            torch.stack(frames)[None], torch.zeros(1, self.initial_frames - 1, m), flag
        )
        shadow = belief  # the same filter fed the clean frames
        weighted = "heteroscedastic" in model.weightings
        plan, trace, devs = None, [], []
        per_joint, errors = np.zeros(len(self.joints)), []
        alphas = {True: [], False: []}
        first = min(occluded) if occluded else None
        spec = env.action_spec()
        dist_start = float((belief.mean[0] - goal_z).norm())
        saturated, planned, beliefs, applied, seen = [], [], [], [], [frames[-1]]
        drift, qp, converged, stalled = [], [], [], []
        for k in range(self.steps):
            result = mpc.plan(model, belief, goal_z, plan)
            controls = torch.as_tensor(result.controls, dtype=belief.mean.dtype)[None]
            plan_end = model.linearize_plan(belief, controls)[2][0, -1]
            planned.append(float((plan_end - goal_z).norm()))
            drift_end = model.linearize_plan(belief, torch.zeros_like(controls))[2][0, -1]
            drift.append(float((drift_end - goal_z).norm()))
            qp_end = torch.as_tensor(result.states[-1], dtype=goal_z.dtype)
            qp.append(float((qp_end - goal_z).norm()))
            converged.append(float(result.converged))
            stalled.append(float(result.stalled))
            beliefs.append(belief)
            u = np.clip(result.controls[0], spec.minimum, spec.maximum)
            applied.append(u)
            saturated.append(float(np.mean(np.abs(u) >= mpc.u_max * (1 - 1e-3))))
            ts = env.step(u)
            q = np.asarray(ts.observation["state"])[self.joints]
            per_joint += self._error(q_goal, q) ** 2
            errors.append(float(np.linalg.norm(self._error(q_goal, q))))
            trace.append(q.copy())
            clean = _frame(ts)
            seen.append(clean)
            image = clean
            if k in occluded:
                image = corrupt(clean[None, None], "occlusion", self.level, gen)[0, 0]
            u_t = torch.as_tensor(u, dtype=torch.float32)[None]
            belief = model.advance(belief, u_t, image[None], flag)
            if first is not None:
                shadow = model.advance(shadow, u_t, clean[None], flag)
                if k >= first:
                    devs.append(float((belief.mean - shadow.mean).norm()))
            if weighted:
                alphas[k in occluded].append(float(model.frame_weights(image[None, None])[0, 0]))
            plan = mpc.shift(result.controls)
        diagnostics = {
            **{f"cost_joint{j}": float(c) for j, c in zip(self.joints, per_joint, strict=True)},
            "final_error": errors[-1],
            "tail_error": float(np.mean(errors[-max(1, self.steps // 3) :])),
            "latent_dev": float(np.mean(devs)) if devs else 0.0,
            "alpha_occluded": finite_mean(alphas[True]),
            "alpha_clean": finite_mean(alphas[False]),
            "goal_dist_start": dist_start,
            "goal_dist_end": float((belief.mean[0] - goal_z).norm()),
            "planned_goal_dist": float(np.mean(planned)),
            "qp_goal_dist": finite_mean(qp),
            "drift_goal_dist": float(np.mean(drift)),
            "converged": float(np.mean(converged)),
            "stalled": float(np.mean(stalled)),
            "saturation": float(np.mean(saturated)),
            **self._open_loop_errors(model, beliefs, np.stack(applied), torch.stack(seen)),
        }
        return float(per_joint.sum()), np.stack(trace), diagnostics

    @torch.no_grad()
    def _open_loop_errors(self, model, beliefs, applied, seen) -> dict[str, float]:
        """``model_se`` and ``static_se`` (module docstring) from every step with ``T`` steps
        after it, as one batched roll: ``beliefs[k]`` before step ``k``, ``applied (K, m)``,
        ``seen (K + 1, C, H, W)`` the clean frames from the one before step 0 on."""
        starts = range(len(beliefs) - self.horizon + 1)
        if not starts:
            return {"model_se": float("nan"), "static_se": float("nan")}
        z = torch.cat([beliefs[k].mean for k in starts])
        hidden = torch.cat([beliefs[k].hidden for k in starts])
        u_all = torch.as_tensor(applied, dtype=z.dtype)
        model_se, static_se = [], []
        for j in range(self.horizon):
            u = u_all[[k + j for k in starts]]
            step = model.dynamics(z, u, hidden)
            z, hidden = matvec(step.A, z) + matvec(step.B, u), step.hidden
            target = seen[[k + j + 1 for k in starts]]
            model_se.append(((model.reconstruct(matvec(step.C, z)) - target) ** 2).sum((1, 2, 3)))
            static_se.append(((seen[list(starts)] - target) ** 2).sum((1, 2, 3)))
        return {
            "model_se": float(torch.stack(model_se).mean()),
            "static_se": float(torch.stack(static_se).mean()),
        }

    def _start_trial(self, ctx, trial: int, m: int):
        """The trial's environment after its ``initial_frames`` (u = 0), and those frames."""
        env = ctx.simulator(random_state=1_000 + trial)
        frames = [_frame(env.reset())]
        for _ in range(self.initial_frames - 1):
            frames.append(_frame(env.step(np.zeros(m))))
        return env, frames

    def _zero_control_cost(self, ctx, q_goal, trial, m: int) -> tuple[np.ndarray, float]:
        """Per-joint cost and final error of ``u = 0`` for all K steps from the trial's start
        (the do-nothing bar)."""
        env, _ = self._start_trial(ctx, trial, m)
        cost = np.zeros(len(self.joints))
        for _ in range(self.steps):
            q = np.asarray(env.step(np.zeros(m)).observation["state"])[self.joints]
            cost += self._error(q_goal, q) ** 2
        return cost, float(np.linalg.norm(self._error(q_goal, q)))

    def _error(self, q_goal: np.ndarray, q: np.ndarray) -> np.ndarray:
        err = q_goal - q
        return (err + np.pi) % (2 * np.pi) - np.pi if self.wrap else err


def _frame(ts) -> torch.Tensor:
    """A ``(1, 64, 64)`` float frame in [0, 1] from a time step's uint8 image."""
    return torch.as_tensor(np.asarray(ts.observation["image"]), dtype=torch.float32)[None] / 255.0
