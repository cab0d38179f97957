"""GGIK sampling throughput (Algorithm 1) vs number of samples and vs DOF, CPU.

Four ways to run the same decoder weights, measured in the same process:

- ``dense_dec``: one batched decoder pass over ``(G*N, nodes, nodes, F)`` tensors;
- ``chunked``: ours, ``GGIK.sample_points`` (prior + decoder), the same batch cut into
  cache-sized chunks of graphs (the edge tensors are memory-bound on a CPU);
- ``loop``: the same dense network called once per sample (what a per-sample solver does);
- ``scatter``: the same EGNN layers on edge lists with ``index_add_`` (the PyG-style
  sparse formulation of the authors' release), checked to give the same points.

Also prints the decoder's GFLOP/s in the ``chunked`` path (decoder FLOPs over the
prior + decoder time) and its fraction of a matmul peak measured in the same run. The
``solve`` column is all of Algorithm 1: prior, chunked decoder, joint-angle recovery, FK
and the best-M selection (``sample_solutions``).

    .venv/bin/python benchmarks/ggik_sampling.py                 # full table (~minutes)
    .venv/bin/python benchmarks/ggik_sampling.py --quick         # a smoke run
"""

from __future__ import annotations

import argparse
import os

import torch
from ggik_reference import scatter_egnn
from timing import best_time
from torch.utils.flop_counter import FlopCounterMode

from robossl_ggik import graph as graphs
from robossl_ggik import robots
from robossl_ggik.graph import graph_batch
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import sample_solutions


def decode_scatter(model: GGIK, g, h_partial, z):
    """``GGIK.decode`` with the scatter EGNN (same weights)."""
    s = z.shape[0]
    pos, dist = model._partial(g)
    cond = torch.cat([h_partial, model._node_features(g)], dim=-1)
    feats = torch.cat([z, cond.expand(s, *cond.shape)], dim=-1).flatten(0, 1)
    n = pos.shape[-2]
    rep = lambda t: t.expand(s, *t.shape).flatten(0, 1)  # noqa: E731
    _, x = scatter_egnn(model.decoder, feats, rep(pos), rep(dist), rep(g["node_mask"]))
    return x.reshape(s, *pos.shape[:-2], n, 3)


def matmul_peak() -> float:
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    t = best_time(lambda: a @ b, 5, warmup=1)
    return 2 * 1024**3 / t / 1e9


def setup(robot, goals_n: int, hidden: int, layers: int):
    torch.manual_seed(0)
    model = GGIK(hidden=hidden, num_layers=layers).eval()
    gen = torch.Generator().manual_seed(0)
    goals = robot.fk(robot.sample(goals_n, gen))
    g = graph_batch(graphs.partial_graph(robot, goals))
    g = {k: v.float() if v.is_floating_point() else v for k, v in g.items()}
    return model, goals, g


@torch.no_grad()
def row(robot, n: int, args) -> dict:
    model, goals, g = setup(robot, args.goals, args.hidden, args.layers)
    h_partial, prior = model.encode_prior(g)
    z = prior.sample(n)
    out = {"dof": robot.dof, "N": n}
    out["dense_dec"] = best_time(lambda: model.decode(g, h_partial, z), args.repeats, warmup=1)
    out["chunked"] = best_time(lambda: model.sample_points(g, n), args.repeats, warmup=1)
    if n <= args.max_loop:
        out["loop_dec"] = best_time(
            lambda: [model.decode(g, h_partial, z[i : i + 1]) for i in range(n)],
            args.repeats,
            warmup=1,
        )
    if n <= args.max_scatter:
        dense = model.decode(g, h_partial, z)
        sparse = decode_scatter(model, g, h_partial, z)
        assert torch.allclose(dense, sparse, atol=1e-4), "scatter variant disagrees"
        out["scatter_dec"] = best_time(
            lambda: decode_scatter(model, g, h_partial, z), args.repeats, warmup=1
        )
    out["solve"] = best_time(
        lambda: sample_solutions(model, robot, goals, num_samples=n, keep=1),
        args.repeats,
        warmup=1,
    )
    with FlopCounterMode(display=False) as fc:
        model.decode(g, h_partial, z)
    out["gflop_dec"] = fc.get_total_flops() / 1e9
    return out


def train_throughput(hidden: int, layers: int, batch: int, repeats: int) -> tuple[float, float]:
    """Training problems/s (forward, backward, AdamW step) and GFLOP per problem, Panda."""
    from robossl_ggik.dataset import IKProblems

    dm = IKProblems(robots="panda", num_train=batch, num_val=0, batch_size=batch)
    dm.setup()
    b = dm.graphs(torch.arange(batch))
    torch.manual_seed(0)
    model = GGIK(hidden=hidden, num_layers=layers)
    opt = torch.optim.AdamW(model.parameters(), 3e-4)

    def step() -> None:
        out = model(b)
        loss = model.reconstruction(out["recon"], b).mean() + out["kl"].mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    with FlopCounterMode(display=False) as fc:
        step()
    return batch / best_time(step, repeats, warmup=1), fc.get_total_flops() / 1e9 / batch


def print_table(rows: list[dict], goals: int, peak: float) -> None:
    cols = ["dof", "N", "dense_dec", "chunked", "loop_dec", "scatter_dec", "solve", "sol/s"]
    cols += ["GFLOP/s", "peak"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        sols = goals * r["N"] / r["solve"]
        gflops = r["gflop_dec"] / r["chunked"]
        cells = [
            str(r["dof"]),
            str(r["N"]),
            f"{1e3 * r['dense_dec']:.1f} ms",
            f"{1e3 * r['chunked']:.1f} ms",
            f"{1e3 * r['loop_dec']:.1f} ms" if "loop_dec" in r else "-",
            f"{1e3 * r['scatter_dec']:.1f} ms" if "scatter_dec" in r else "-",
            f"{1e3 * r['solve']:.1f} ms",
            f"{sols:.0f}",
            f"{gflops:.1f}",
            f"{100 * gflops / peak:.0f}%",
        ]
        print("| " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=1, help="goals per call (G)")
    parser.add_argument("--hidden", type=int, default=128)
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--max-loop", type=int, default=64, help="largest N for the loop")
    parser.add_argument("--max-scatter", type=int, default=1024)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument(
        "--train", action="store_true", help="also measure training throughput (slow)"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    samples = [1, 4, 16, 64, 256, 1024]
    dofs = [6, 12, 18, 24, 30, 36]
    if args.quick:
        samples, dofs, args.repeats = [1, 16], [6, 12], 1
    peak = matmul_peak()
    print(
        f"threads={args.threads} load={os.getloadavg()[0]:.1f} goals={args.goals} "
        f"model=hidden {args.hidden} x {args.layers} layers; 1024^2 matmul peak {peak:.1f} GFLOP/s"
    )
    print("\nPanda (7 DOF), time vs number of samples N per goal:\n")
    panda = robots.get("panda")
    print_table([row(panda, n, args) for n in samples], args.goals, peak)
    print("\nRandom robots (Algorithm 2), time vs DOF at N = 32:\n")
    rand = [row(robots.random(k, k), 32, args) for k in dofs]
    print_table(rand, args.goals, peak)
    if args.train:
        print("\nTraining (Panda, forward + backward + AdamW):\n")
        print("| width x layers | batch | problems/s | GFLOP/problem | GFLOP/s | peak |")
        print("|---|---|---|---|---|---|")
        for hidden, layers, batch in ((64, 4, 64), (128, 5, 128)):
            rate, gflop = train_throughput(hidden, layers, batch, args.repeats)
            print(
                f"| {hidden} x {layers} | {batch} | {rate:.1f} | {gflop:.2f} | "
                f"{rate * gflop:.1f} | {100 * rate * gflop / peak:.0f}% |"
            )


if __name__ == "__main__":
    main()
