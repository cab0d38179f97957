"""Local IK solvers side by side on the same random reachable Panda goals.

Goals are FK of joint configurations drawn uniformly inside the Panda's limits (fixed seed).
Every method gets random seeds inside the limits; a goal counts as solved when some returned
configuration is within 1 mm and 1 degree, checked with our float64 FK for every method.

    .venv/bin/python benchmarks/ggik_local_solver.py                 # 1000 goals, all methods
    .venv/bin/python benchmarks/ggik_local_solver.py --goals 200 --methods ours,pk

Peers (``pip install -e 'plugins/ggik[bench]'``): ikpy (scipy least squares, one goal at a time,
restarting from a new random seed until success, at most --seeds tries) and pytorch-kinematics
(batched pseudo-inverse IK with --seeds retries per goal, stopping a goal at its first success).
Ours runs in one batch of (goals x seeds), in float32 and float64, stopping a goal at its first
success ("any") and, to polish every seed, without stopping ("each").
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import torch

from robossl_ggik import kinematics as kin
from robossl_ggik import robots
from robossl_ggik.local_solver import solve_local

POS_TOL, ROT_TOL = 1e-3, math.radians(1.0)


def _urdf() -> str:
    return str(resources.files("robossl_ggik") / "data" / "panda_arm.urdf")


def _success(robot, q: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
    """``(G, S)`` bool: configuration within 1 mm / 1 deg of its goal (float64 FK)."""
    pos, rot = kin.pose_error(robot.fk(q.double()), goals.double().unsqueeze(1))
    return (pos < POS_TOL) & (rot < ROT_TOL) & robot.within_limits(q.double(), tol=1e-6)


def run_ours(robot, goals, seeds, iters, dtype, stop, seed):
    gen = torch.Generator().manual_seed(seed)
    start = time.perf_counter()
    sol = solve_local(
        robot, goals.to(dtype), num_seeds=seeds, iters=iters, generator=gen, stop=stop
    )
    elapsed = time.perf_counter() - start
    return _success(robot, sol.q, goals), elapsed


def run_pk(robot, goals, seeds, iters, seed):
    import pytorch_kinematics as pk

    torch.manual_seed(seed)
    chain = pk.build_serial_chain_from_urdf(Path(_urdf()).read_text(), "panda_link8")
    limits = torch.stack([robot.lower, robot.upper], -1).float()
    ik = pk.PseudoInverseIK(
        chain,
        pos_tolerance=POS_TOL,
        rot_tolerance=ROT_TOL,
        num_retries=seeds,
        joint_limits=limits,
        max_iterations=iters,
        early_stopping_any_converged=True,
        lr=0.2,
    )
    start = time.perf_counter()
    sol = ik.solve(pk.Transform3d(matrix=goals.float()))
    elapsed = time.perf_counter() - start
    return _success(robot, sol.solutions.detach(), goals), elapsed


def run_ikpy(robot, goals, seeds, seed):
    import ikpy.chain

    warnings.filterwarnings("ignore", module="ikpy")
    chain = ikpy.chain.Chain.from_urdf_file(
        _urdf(), base_elements=["panda_link0"], active_links_mask=[False] + [True] * 7 + [False]
    )
    rng = torch.Generator().manual_seed(seed)
    solved = torch.zeros(goals.shape[0], 1, dtype=torch.bool)
    tries = 0
    start = time.perf_counter()
    for g in range(goals.shape[0]):
        target = goals[g].numpy()
        for _ in range(seeds):
            tries += 1
            q0 = robot.sample(1, rng)[0].numpy()
            q = chain.inverse_kinematics_frame(
                target, initial_position=np.r_[0.0, q0, 0.0], orientation_mode="all"
            )
            q = torch.from_numpy(np.asarray(q[1:8], dtype=np.float64)).view(1, 1, 7)
            if _success(robot, q, goals[g : g + 1]).item():
                solved[g] = True
                break
    elapsed = time.perf_counter() - start
    return solved, elapsed, tries


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--goals", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=32, help="seeds / retries per goal")
    parser.add_argument("--iters", type=int, default=100, help="iterations per seed")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", default="ours,pk,ikpy")
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="runs of the batched methods; the fastest counts (shared machine)",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    methods = set(args.methods.split(","))

    robot = robots.get("panda")
    goals = robot.fk(robot.sample(args.goals, torch.Generator().manual_seed(args.seed)))
    G, S = args.goals, args.seeds
    rows = []

    def best_of(fn, *fargs):
        runs = [fn(*fargs) for _ in range(max(args.repeat, 1))]
        return runs[0][0], min(r[1] for r in runs)

    def add(name, ok, seconds, note=""):
        rows.append((name, 100 * ok.any(1).float().mean().item(), 1e3 * seconds / G, note))

    if "ours" in methods:
        for dtype, label in ((torch.float32, "f32"), (torch.float64, "f64")):
            ok, t = best_of(run_ours, robot, goals, S, args.iters, dtype, "any", args.seed + 1)
            add(f"robossl LM, {S} seeds, stop at first ({label})", ok, t)
        ok, t = best_of(run_ours, robot, goals, S, args.iters, torch.float32, "each", args.seed + 1)
        share = 100 * ok.float().mean().item()
        per_solution = 1e3 * t / max(ok.sum().item(), 1)
        note = f"{share:.1f}% of seeds solved, {per_solution:.3f} ms per solution"
        add(f"robossl LM, {S} seeds, all polished (f32)", ok, t, note)
    if "pk" in methods:
        ok, t = best_of(run_pk, robot, goals, S, args.iters, args.seed + 1)
        add(f"pytorch-kinematics PseudoInverseIK, {S} retries", ok, t)
    if "ikpy" in methods:
        ok, t, tries = run_ikpy(robot, goals, S, args.seed + 1)
        add(f"ikpy, up to {S} restarts", ok, t, f"{tries / G:.2f} tries per goal")

    print(
        f"Panda, {G} random reachable goals (seed {args.seed}), success = 1 mm and 1 deg, "
        f"{args.iters} iterations, torch threads {args.threads}, batched methods: fastest of "
        f"{args.repeat} runs"
    )
    print("| method | success [%] | ms per goal | note |\n| --- | ---: | ---: | --- |")
    for name, succ, ms, note in rows:
        print(f"| {name} | {succ:.1f} | {ms:.3f} | {note} |")


if __name__ == "__main__":
    main()
