"""Local IK solvers side by side on the same random reachable Panda goals.

Goals are FK of joint configurations drawn uniformly inside the Panda's limits (fixed seed).
Every method gets random seeds inside the limits (the GGIK row: the shipped model's samples
first); a goal counts as solved when some returned configuration is within 1 mm and 1 degree,
checked with our float64 FK for every method.

    .venv/bin/python plugins/ggik/benchmarks/local_solver.py  # 1000 goals, all methods
    .venv/bin/python plugins/ggik/benchmarks/local_solver.py --goals 200 --methods ours,solve,pk

Peers (``pip install -e 'plugins/ggik[bench]'``): ikpy (scipy least squares, one goal at a time,
restarting from a new random seed until success, at most --seeds tries) and pytorch-kinematics
(batched pseudo-inverse IK with --seeds retries per goal, stopping a goal at its first success).
Ours runs in one batch of (goals x seeds), in float32 and float64, stopping a goal at its first
success ("any") and, to polish every seed, without stopping ("each"); then random restarts in
waves (``solve_restarts``) and the public ``robossl_ggik.solve(..., refine=True)``, from random
seeds and (``--methods ggik``) from the shipped model's samples, with the time split into
sampling and local solver. Times are wall clock and CPU time of this process, so a shared
machine's load (printed) shows as the gap between the two.
"""

from __future__ import annotations

import argparse
import math
import os
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import torch

import robossl_ggik
from robossl.evaluation import markdown_table
from robossl_robots import kinematics as kin
from robossl_robots import robots
from robossl_robots.ik import inverse_kinematics
from robossl_robots.local_solver import WAVES, solve_local, solve_restarts

POS_TOL, ROT_TOL = 1e-3, math.radians(1.0)


def _urdf() -> str:
    return str(resources.files("robossl_robots") / "data" / "panda_arm.urdf")


def _success(robot, q: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
    """``(G, S)`` bool: configuration within 1 mm / 1 deg of its goal (float64 FK)."""
    pos, rot = kin.pose_error(robot.fk(q.double()), goals.double().unsqueeze(1))
    return (pos < POS_TOL) & (rot < ROT_TOL) & robot.within_limits(q.double(), tol=1e-6)


def _timed(fn, *args, **kwargs):
    """``(result, wall seconds, CPU seconds of this process)``."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def run_ours(robot, goals, seeds, iters, dtype, stop, seed):
    gen = torch.Generator().manual_seed(seed)
    sol, wall, cpu = _timed(
        solve_local, robot, goals.to(dtype), num_seeds=seeds, iters=iters, generator=gen, stop=stop
    )
    return _success(robot, sol.q, goals), wall, cpu, sol


def run_restarts(robot, goals, seed):
    gen = torch.Generator().manual_seed(seed)
    sol, wall, cpu = _timed(solve_restarts, robot, goals.float(), generator=gen)
    return _success(robot, sol.q, goals), wall, cpu


def run_solve(robot, goals, seed, **kwargs):
    gen = torch.Generator().manual_seed(seed)
    res, wall, cpu = _timed(robossl_ggik.solve, robot, goals, refine=True, generator=gen, **kwargs)
    return _success(robot, res.q, goals), wall, cpu


def run_ggik(robot, goals, samples, seed):
    """The two calls of ``solve(..., refine=True, seeds="ggik", stop="any")``, timed apart."""
    from robossl_ggik.checkpoints import load_model, shipped_checkpoint
    from robossl_ggik.sampling import sample_solutions

    model = load_model(shipped_checkpoint(robot.name))
    gen = torch.Generator().manual_seed(seed)
    best, s_wall, s_cpu = _timed(sample_solutions, model, robot, goals, samples, samples, gen)
    res, r_wall, r_cpu = _timed(
        inverse_kinematics, robot, goals, samples, seeds=best.q, stop="any", generator=gen
    )
    # how much the samples help: the first wave from them against one from random seeds
    first = {
        name: solve_local(
            robot,
            goals.float(),
            q0,
            WAVES[0][1],
            num_seeds=samples,
            stop="any",
            generator=torch.Generator().manual_seed(seed),
        ).converged.any(1)
        for name, q0 in (("ggik", best.q.float()), ("random", None))
    }
    hp = model.hparams
    share = {name: 100 * solved.float().mean().item() for name, solved in first.items()}
    info = (
        f"shipped model: {hp['backbone']}, nodes {hp['hidden']}, MLPs "
        f"{hp.get('mlp_hidden') or hp['hidden']}, {hp['num_layers']} layers; "
        f"its {samples} samples solve {share['ggik']:.1f} % of goals in {WAVES[0][1]} "
        f"iterations, {samples} random seeds {share['random']:.1f} %"
    )
    return _success(robot, res.q, goals), (s_wall, r_wall), (s_cpu, r_cpu), info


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
    sol, wall, cpu = _timed(ik.solve, pk.Transform3d(matrix=goals.float()))
    return _success(robot, sol.solutions.detach(), goals), wall, cpu


def run_ikpy(robot, goals, seeds, seed):
    import ikpy.chain

    warnings.filterwarnings("ignore", module="ikpy")
    chain = ikpy.chain.Chain.from_urdf_file(
        _urdf(), base_elements=["panda_link0"], active_links_mask=[False] + [True] * 7 + [False]
    )
    rng = torch.Generator().manual_seed(seed)
    solved = torch.zeros(goals.shape[0], 1, dtype=torch.bool)
    tries = 0
    start, cpu = time.perf_counter(), time.process_time()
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
    return solved, time.perf_counter() - start, time.process_time() - cpu, tries


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--goals", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=32, help="seeds / retries per goal")
    parser.add_argument("--iters", type=int, default=100, help="iterations per seed")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", default="ours,solve,ggik,pk,ikpy")
    parser.add_argument("--samples", type=int, default=4, help="GGIK samples per goal (ggik)")
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="runs of the batched methods; the fastest counts (shared machine)",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    methods = set(args.methods.split(","))
    load_before = os.getloadavg()

    robot = robots.get("panda")
    goals = robot.fk(robot.sample(args.goals, torch.Generator().manual_seed(args.seed)))
    G, S = args.goals, args.seeds
    rows, notes = [], []

    def best_of(fn, *fargs, **fkwargs):
        runs = [fn(*fargs, **fkwargs) for _ in range(max(args.repeat, 1))]
        fastest = min(runs, key=lambda r: r[1])
        return runs[0][0], fastest[1], min(r[2] for r in runs), fastest

    def add(name, ok, wall, cpu, note=""):
        success = 100 * ok.any(1).float().mean().item()
        rows.append((name, success, 1e3 * wall / G, 1e3 * cpu / G, note))

    if "ours" in methods:
        for dtype, label in ((torch.float32, "f32"), (torch.float64, "f64")):
            ok, t, c, _ = best_of(
                run_ours, robot, goals, S, args.iters, dtype, "any", args.seed + 1
            )
            add(f"robossl LM, {S} seeds, stop at first ({label})", ok, t, c)
        ok, t, c, run = best_of(
            run_ours, robot, goals, S, args.iters, torch.float32, "each", args.seed + 1
        )
        sol = run[3]
        its = sol.iterations[sol.converged].double()
        q50, q75 = (int(its.quantile(p)) for p in (0.5, 0.75))
        share = 100 * ok.float().mean().item()
        per_solution = 1e3 * t / max(ok.sum().item(), 1)
        note = (
            f"{share:.1f}% of seeds solved, {per_solution:.3f} ms per solution; converged "
            f"seeds took {q50} iterations (median), {q75} (75 %)"
        )
        add(f"robossl LM, {S} seeds, all polished (f32)", ok, t, c, note)
        ok, t, c, _ = best_of(run_restarts, robot, goals, args.seed + 1)
        waves = ", ".join(f"{n}x{it}" for n, it in WAVES)
        add("robossl LM, restarts in waves (f32)", ok, t, c, f"waves (seeds x iterations): {waves}")
    if "solve" in methods:
        for label, kwargs in (
            ("keep=1, stop='any'", dict(keep=1, stop="any")),
            ("num_samples=32, keep=4", dict(num_samples=32, keep=4)),
        ):
            ok, t, c, _ = best_of(run_solve, robot, goals, args.seed + 1, **kwargs)
            note = "random seeds (the default)" + (
                "; restarts until 4 converged per goal (stop='each')" if "keep=4" in label else ""
            )
            add(f"robossl_ggik.solve(refine=True, {label})", ok, t, c, note)
    if "ggik" in methods:
        n = args.samples
        ok, (s_wall, r_wall), (s_cpu, r_cpu), info = run_ggik(robot, goals, n, args.seed + 1)
        split = (
            f"sampling {1e3 * s_wall / G:.3f} ms + local solver {1e3 * r_wall / G:.3f} ms per "
            f"goal (CPU {1e3 * s_cpu / G:.3f} + {1e3 * r_cpu / G:.3f}); one run"
        )
        name = (
            f"robossl_ggik.solve(refine=True, keep={n}, num_samples={n}, seeds='ggik', stop='any')"
        )
        add(name, ok, s_wall + r_wall, s_cpu + r_cpu, split)
        notes.append(info)
    if "pk" in methods:
        ok, t, c, _ = best_of(run_pk, robot, goals, S, args.iters, args.seed + 1)
        add(f"pytorch-kinematics PseudoInverseIK, {S} retries", ok, t, c)
    if "ikpy" in methods:
        ok, t, c, tries = run_ikpy(robot, goals, S, args.seed + 1)
        add(f"ikpy, up to {S} restarts", ok, t, c, f"{tries / G:.2f} tries per goal; one run")

    load_after = os.getloadavg()
    print(
        f"Panda, {G} random reachable goals (seed {args.seed}), success = 1 mm and 1 deg, "
        f"{args.iters} iterations, torch threads {args.threads}, batched methods: fastest of "
        f"{args.repeat} runs"
    )
    print(
        f"load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in load_before)}; "
        f"after: {', '.join(f'{x:.2f}' for x in load_after)} ({os.cpu_count()} cores)"
    )
    for note in notes:
        print(note)
    # The reference is the random-seed solver (the item 4), first row of "ours".
    reference = next((r[3] for r in rows if "stop at first (f32)" in r[0]), None)
    table = [
        {
            "method": name,
            "success [%]": f"{succ:.1f}",
            "ms per goal": f"{ms:.3f}",
            "CPU ms per goal": f"{cpu_ms:.3f}",
            "CPU time / random seeds": f"{cpu_ms / reference:.2f}x" if reference else "-",
            "note": note,
        }
        for name, succ, ms, cpu_ms, note in rows
    ]
    print(markdown_table(table), end="")


if __name__ == "__main__":
    main()
