"""Batched local IK: Levenberg-Marquardt on the SE(3) error with joint limits (section 4.8.5).

The dissertation refines GGIK samples with TRAC-IK; this is our batched counterpart: every
(goal, seed) pair runs damped least squares with its own adaptive damping, steps are projected
onto the joint limits, and a step is accepted only when it lowers the weighted pose error, so the
returned configuration is always the best one found (an unreachable goal returns its best effort
and its errors, never an exception).

Speed: the solver works on "structure of arrays" tensors (one row per matrix entry, the batch in
the last dimension) so each operation is one vectorised kernel over all active problems, fixed
link transforms are applied with their zero and unit entries skipped, the 6x6 damped normal
equations are solved by a Cholesky over whole columns, and converged problems leave the active
set. :func:`solve_restarts` spends the seeds where they pay: short waves of few random seeds
first, longer and wider ones only for the goals still unsolved.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import torch
from torch import Tensor

from robossl.errors import ConfigError
from robossl.validation import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    validated,
)
from robossl_robots import kinematics as kin
from robossl_robots.robots import Robot


class LocalSolution(NamedTuple):
    """Result of :func:`solve_local`, shapes ``(G, S, ...)``.

    Attributes:
        q: best configuration found per (goal, seed), inside the joint limits.
        pos_err: position error in metres.
        rot_err: rotation error |log(R^T R_goal)| in radians.
        converged: both errors below the solver's tolerances.
        iterations: iterations run per (goal, seed) (int tensor).
    """

    q: Tensor
    pos_err: Tensor
    rot_err: Tensor
    converged: Tensor
    iterations: Tensor


#: Metres per radian in the solver's cost |e_pos|^2 + (ROT_WEIGHT * e_rot)^2 (the default).
ROT_WEIGHT = 0.2

#: The default waves of :func:`solve_restarts`, ``(seeds per goal, iterations per seed)``.
#: Random Panda seeds that converge at all mostly do so fast
#: (plugins/ggik/benchmarks/local_solver.py, "all polished" row: median 9 iterations, 3 in 4
#: within 23), while fewer than half converge within 100: many short tries first, long ones
#: only for the goals left, cost less than running 32 seeds side by side until the first
#: converges (0.13 against 0.26 CPU ms per goal there), at the same success.
WAVES: tuple[tuple[int, int], ...] = ((8, 12), (32, 12), (128, 100))


class _Links:
    """Fixed link transforms as (3, 4) coefficient tables of Python floats (one robot)."""

    def __init__(self, robot: Robot, dtype: torch.dtype):
        self.base = robot.chain.base.to(dtype)[:3]  # (3, 4)
        self.links = [robot.chain.links[k].tolist() for k in range(robot.dof)]

    def apply(self, cols: list[tuple[Tensor, float]], k: int) -> list[tuple[Tensor, float]]:
        """``T @ links[k]`` for T given as four signed ``(3, A)`` columns ``(t, sign)``.

        A column is ``sign * t``: DH links permute and negate the rotation's columns, so most
        entries cost no kernel at all; zero entries are skipped and sums are one fused add.
        """
        L = self.links[k]
        out = []
        for j in range(4):
            acc, sign = cols[3] if j == 3 else (None, 1.0)
            for i in range(3):
                c = L[i][j]
                if c == 0.0:
                    continue
                t, s = cols[i]
                if acc is None:
                    acc, sign = (t, c * s) if abs(c) == 1.0 else (t * (c * s), 1.0)
                else:
                    acc = torch.add(acc, t, alpha=c * s * sign)
            out.append((torch.zeros_like(cols[0][0]), 1.0) if acc is None else (acc, sign))
        return out


def _signed(col: tuple[Tensor, float]) -> Tensor:
    t, sign = col
    return t if sign == 1.0 else -t


def _fk_soa(links: _Links, q: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """FK on ``q (dof, A)``: end-effector columns ``(4, 3, A)`` (three rotation columns, then
    the position), joint axes and origins ``(dof, 3, A)``.

    T is carried as a list of its signed columns so that no joint needs a stack or a copy;
    every stack is along the leading dimension (a plain copy, where stacking into an inner
    dimension was a third of the solver's time).
    """
    A = q.shape[1]
    cols = [(links.base[:, j].unsqueeze(-1).expand(3, A), 1.0) for j in range(4)]
    cs = torch.cat([torch.cos(q), torch.sin(q)])
    cs = {1.0: cs, -1.0: -cs}  # the signed cos and sin rows, two kernels for all joints
    n = q.shape[0]
    axes, origins = [], []
    for k in range(n):
        axes.append(cols[2])
        origins.append(cols[3][0])
        (t0, s0), (t1, s1) = cols[0], cols[1]
        c0, c1 = cs[s0], cs[s1]
        new0 = torch.addcmul(t0 * c0[k], t1, c1[n + k])  # x c + y s
        new1 = torch.addcmul(t1 * c1[k], t0, c0[n + k], value=-1.0)  # y c - x s
        cols = links.apply([(new0, 1.0), (new1, 1.0), cols[2], cols[3]], k)
    T = torch.stack([_signed(c) for c in cols])
    return T, torch.stack([_signed(a) for a in axes]), torch.stack(origins)


def _norm3(x: Tensor) -> Tensor:
    """Euclidean norm over the leading size-3 dimension."""
    return (x * x).sum(0).sqrt()


def _error(T: Tensor, goal: Tensor, rot_weight: float) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Weighted error 6-vector ``(6, A)``, cost, position and rotation errors of ``T (4, 3, A)``.

    The rotation part is log(R_goal R^T) in the world frame (matching the geometric Jacobian);
    close to pi its axis is ill-defined, there the direction is kept and the magnitude capped.
    """
    R, p = T[:3], T[3]  # R[k, j] = R_jk
    Rg, pg = goal[:3], goal[3]
    M = (Rg.unsqueeze(2) * R.unsqueeze(1)).sum(0)  # R_goal R^T, (3, 3, A)
    v = torch.stack([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) * 0.5
    sin = _norm3(v)
    cos = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1)
    theta = torch.atan2(sin, cos)
    scale = torch.where(sin > 1e-7, theta / sin.clamp_min(1e-2 * (theta > 3.0)), 1.0)
    e_pos = pg - p
    e = torch.cat([e_pos, v * (scale * rot_weight)], dim=0)
    pos_err = _norm3(e_pos)
    cost = pos_err**2 + (rot_weight * theta) ** 2
    return e, cost, pos_err, theta


def _jacobian(T: Tensor, axes: Tensor, origins: Tensor, rot_weight: float) -> Tensor:
    """Weighted geometric Jacobian ``(6, dof, A)`` (linear; angular, world frame)."""
    z = [axes[:, i] for i in range(3)]  # (dof, A) each
    r = T[3].unsqueeze(0) - origins
    r = [r[:, i] for i in range(3)]
    return torch.stack(
        [
            torch.addcmul(z[1] * r[2], z[2], r[1], value=-1.0),
            torch.addcmul(z[2] * r[0], z[0], r[2], value=-1.0),
            torch.addcmul(z[0] * r[1], z[1], r[0], value=-1.0),
            z[0] * rot_weight,
            z[1] * rot_weight,
            z[2] * rot_weight,
        ]
    )


def _damped_step(J: Tensor, e: Tensor, lam: Tensor) -> Tensor:
    """``J^T (J J^T + lam I)^-1 e`` for ``J (6, dof, A)``, by a column-wise 6x6 Cholesky.

    Every step works on whole columns of the lower triangle (a ``(6 - j, A)`` tensor for
    column j), so the factorisation and both triangular solves take about 100 vectorised
    kernels instead of one per matrix entry: at small active sets the solver is bound by the
    number of kernels, not by arithmetic.
    """
    n = J.shape[0]
    cols, diag = [], []
    for j in range(n):
        v = (J[j:] * J[j]).sum(1)  # rows j.. of column j of J J^T
        v[0] += lam
        for k in range(j):
            v.addcmul_(cols[k][j - k :], cols[k][j - k], value=-1.0)
        d = v[0].clamp_min(1e-30).sqrt()
        cols.append(v / d)
        diag.append(d)
    x = e.clone()
    for j in range(n):  # forward: L y = e
        x[j] /= diag[j]
        x[j + 1 :].addcmul_(cols[j][1:], x[j], value=-1.0)
    for j in reversed(range(n)):  # backward: L^T x = y
        if j < n - 1:
            x[j] -= (cols[j][1:] * x[j + 1 :]).sum(0)
        x[j] /= diag[j]
    return (J * x.unsqueeze(1)).sum(0)  # (dof, A)


def _check_inputs(robot: Robot, goals: Tensor, q0: Tensor | None, goals_checked: bool) -> None:
    if not goals_checked:
        kin.check_poses(goals, "goals")
    if goals.ndim != 3:
        raise ConfigError(f"goals must have shape (G, 4, 4), got {tuple(goals.shape)}")
    if q0 is not None:
        if (
            not isinstance(q0, Tensor)
            or q0.ndim != 3
            or q0.shape[0] != goals.shape[0]
            or q0.shape[2] != robot.dof
        ):
            shape = tuple(q0.shape) if isinstance(q0, Tensor) else type(q0).__name__
            raise ConfigError(
                f"q0 must have shape (G={goals.shape[0]}, S, dof={robot.dof}), got {shape}"
            )
        if not torch.isfinite(q0).all():
            raise ConfigError("q0 contains NaN or inf")


@validated
def solve_local(
    robot: Robot,
    goals: Tensor,
    q0: Tensor | None = None,
    iters: NonNegativeInt = 100,
    *,
    num_seeds: PositiveInt = 32,
    generator: torch.Generator | None = None,
    pos_tol: NonNegativeFloat = 1e-5,
    rot_tol: NonNegativeFloat = 1e-5,
    rot_weight: NonNegativeFloat = ROT_WEIGHT,
    damping: PositiveFloat = 0.1,
    stop: Literal["each", "any"] = "each",
    solutions: PositiveInt = 1,
    goals_checked: bool = False,
) -> LocalSolution:
    """Refine seeds ``q0 (G, S, dof)`` (or ``num_seeds`` uniform random ones) towards goals.

    Args:
        robot: the manipulator.
        goals: end-effector goals ``(G, 4, 4)``; their dtype is the solver's dtype.
        q0: initial configurations, e.g. GGIK samples; projected onto the joint limits first.
        iters: maximum LM iterations per seed.
        num_seeds: seeds per goal when ``q0`` is None.
        generator: randomness for the random seeds.
        pos_tol, rot_tol: a seed stops once both errors are below these (metres, radians).
        rot_weight: metres per radian in the cost |e_pos|^2 + (rot_weight * e_rot)^2.
        damping: initial LM damping; it adapts per seed (x0.3 on success, x4 on failure).
        stop: "each" (every seed runs to convergence) or "any" (a goal stops all its seeds as
            soon as ``solutions`` of them converged: the cheapest way to get one solution, or
            a few, per goal).
        solutions: converged seeds that end a goal under ``stop="any"``.
        goals_checked: the caller has checked ``goals`` already (``ik.inverse_kinematics``
            does), so they are not checked a second time.

    Returns:
        :class:`LocalSolution` with ``q (G, S, dof)`` and its errors.
    """
    _check_inputs(robot, goals, q0, goals_checked)
    dtype = goals.dtype if goals.dtype.is_floating_point else torch.float64
    goals = goals.to(dtype)
    G = goals.shape[0]
    lo, hi = robot.lower.to(dtype), robot.upper.to(dtype)
    if q0 is None:
        q0 = robot.sample(G * num_seeds, generator, dtype).reshape(G, num_seeds, robot.dof)
    S = q0.shape[1]
    q_all = torch.clamp(q0.to(dtype), lo, hi).reshape(G * S, robot.dof).T.contiguous()
    iters_all = torch.zeros(G * S, dtype=torch.long)
    seen = torch.zeros(G * S, dtype=torch.bool)  # stop="any": seeds that converged
    links = _Links(robot, dtype)
    goal_soa = goals[:, :3, :].permute(2, 1, 0).repeat_interleave(S, dim=2)  # (4, 3, G*S)
    lo_c, hi_c = lo.unsqueeze(-1), hi.unsqueeze(-1)

    active = torch.arange(G * S)
    owner = active // S  # the goal of each active row
    q = q_all.clone()
    goal = goal_soa
    T, axes, origins = _fk_soa(links, q)
    e, cost, pos_err, rot_err = _error(T, goal, rot_weight)
    J = _jacobian(T, axes, origins, rot_weight)
    lam = torch.full((G * S,), float(damping), dtype=dtype)
    for _ in range(int(iters)):
        ok = (pos_err < pos_tol) & (rot_err < rot_tol)
        finished = ok | (lam > 1e9)  # converged or stuck
        if stop == "any":
            seen[active[ok]] = True
            finished = finished | (seen.view(G, S).sum(1) >= solutions)[owner]
        # compacting the active set costs a copy of every state tensor: do it in bulk
        n_finished = int(finished.sum())
        if n_finished and (8 * n_finished >= active.numel() or active.numel() < 4096):
            q_all[:, active[finished]] = q[:, finished]
            keep = ~finished
            active, q, goal, e, cost, pos_err, rot_err, lam = (
                active[keep],
                q[:, keep],
                goal[..., keep],
                e[:, keep],
                cost[keep],
                pos_err[keep],
                rot_err[keep],
                lam[keep],
            )
            J, finished, owner = J[..., keep], finished[keep], owner[keep]
        if active.numel() == 0:
            break
        iters_all.index_add_(0, active, (~finished).long())  # finished rows not compacted yet
        dq = _damped_step(J, e, lam)
        q_new = torch.minimum(torch.maximum(q + dq, lo_c), hi_c)
        T_new, axes_new, origins_new = _fk_soa(links, q_new)
        e_new, cost_new, pos_new, rot_new = _error(T_new, goal, rot_weight)
        better = cost_new < cost
        J_new = _jacobian(T_new, axes_new, origins_new, rot_weight)
        q = torch.where(better, q_new, q)
        e = torch.where(better, e_new, e)
        torch.where(better, J_new, J, out=J)  # in place: J is the largest state tensor
        cost = torch.where(better, cost_new, cost)
        pos_err = torch.where(better, pos_new, pos_err)
        rot_err = torch.where(better, rot_new, rot_err)
        lam = torch.where(better, (lam * 0.3).clamp_min(1e-9), lam * 4.0)
    q_all[:, active] = q
    q_out = q_all.T.reshape(G, S, robot.dof)
    pos, rot = kin.pose_error(robot.fk(q_out), goals.unsqueeze(1))
    converged = (pos < pos_tol) & (rot < rot_tol)
    return LocalSolution(q_out, pos, rot, converged, iters_all.view(G, S))


@validated
def solve_restarts(
    robot: Robot,
    goals: Tensor,
    q0: Tensor | None = None,
    waves: tuple[tuple[PositiveInt, NonNegativeInt], ...] = WAVES,
    *,
    keep: PositiveInt = 1,
    solutions: PositiveInt = 1,
    generator: torch.Generator | None = None,
    pos_tol: NonNegativeFloat = 1e-5,
    rot_tol: NonNegativeFloat = 1e-5,
    rot_weight: NonNegativeFloat = ROT_WEIGHT,
    damping: PositiveFloat = 0.1,
    goals_checked: bool = False,
) -> LocalSolution:
    """Converged configurations per goal at the least work: random restarts in waves.

    Each wave ``(seeds, iters)`` runs :func:`solve_local` on the goals with fewer than
    ``solutions`` converged configurations so far, from ``seeds * solutions`` fresh uniform
    random seeds each, for at most ``iters`` iterations per seed, a goal stopping once
    ``solutions`` of the wave's seeds converged. ``q0`` (e.g. GGIK samples), when given, is an extra
    first wave with the first wave's iterations. Seeds that need many iterations are rarely
    the only way to a goal, so short waves solve most goals and the long, wide waves run only
    for the hard ones (see :data:`WAVES`).

    Args:
        robot: the manipulator.
        goals: end-effector goals ``(G, 4, 4)``; their dtype is the solver's dtype.
        q0: seeds ``(G, S, dof)`` tried before the random ones.
        waves: ``(seeds per goal, iterations per seed)`` of the random waves, in order.
        keep: configurations returned per goal, converged ones first, then by cost (the first
            wave draws at least ``keep`` seeds).
        solutions: converged configurations wanted per goal (at most ``keep``).
        generator: randomness for the random seeds.
        pos_tol, rot_tol, rot_weight, damping: as in :func:`solve_local`.
        goals_checked: the caller has checked ``goals`` already.

    Returns:
        :class:`LocalSolution` of shape ``(G, keep, ...)``: per goal the converged
        configurations first, then the rest by cost |e_pos|^2 + (rot_weight * e_rot)^2, with
        their iterations. Goals no wave solves return their best effort.
    """
    _check_inputs(robot, goals, q0, goals_checked)
    if not waves:
        raise ConfigError("waves must name at least one (seeds, iterations) wave")
    if solutions > keep:
        raise ConfigError(f"solutions={solutions} must be at most keep={keep}")
    dtype = goals.dtype if goals.dtype.is_floating_point else torch.float64
    goals = goals.to(dtype)
    plan: list[tuple[Tensor | None, int, int]] = [(None, n * solutions, it) for n, it in waves]
    plan[0] = (None, max(plan[0][1], keep), plan[0][2])
    if q0 is not None:
        if q0.shape[1] < keep:
            raise ConfigError(f"keep={keep} must be at most the {q0.shape[1]} seeds of q0")
        plan.insert(0, (q0.to(dtype), q0.shape[1], waves[0][1]))
    best = None
    found = torch.zeros(goals.shape[0], dtype=torch.long)
    todo = torch.arange(goals.shape[0])
    tol = dict(pos_tol=pos_tol, rot_tol=rot_tol, rot_weight=rot_weight, damping=damping)
    for i, (seeds, width, iters) in enumerate(plan):
        if i and todo.numel() == 0:
            break
        sol = solve_local(
            robot,
            goals[todo],
            None if seeds is None else seeds[todo],
            iters,
            num_seeds=width,
            generator=generator,
            stop="any",
            solutions=solutions,
            goals_checked=True,
            **tol,
        )
        if best is None:
            best = _best_first(sol, keep, rot_weight)
        else:
            both = LocalSolution(
                *(torch.cat([b[todo], s], 1) for b, s in zip(best, sol, strict=True))
            )
            for b, m in zip(best, _best_first(both, keep, rot_weight), strict=True):
                b[todo] = m
        found[todo] += sol.converged.sum(1)
        todo = todo[found[todo] < solutions]
    return best


def _best_first(sol: LocalSolution, keep: int, rot_weight: float) -> LocalSolution:
    """The ``keep`` best configurations per goal of ``sol (G, S, ...)``: converged, then cost."""
    cost = sol.pos_err**2 + (rot_weight * sol.rot_err) ** 2
    order = torch.where(sol.converged, cost, cost + 1e3).argsort(dim=1)[:, :keep]
    q = torch.gather(sol.q, 1, order.unsqueeze(-1).expand(*order.shape, sol.q.shape[-1]))
    rest = (torch.gather(t, 1, order) for t in sol[1:])
    return LocalSolution(q, *rest)
