"""GGIK sampling throughput (Algorithm 1): ours beside the authors' formulation, CPU or GPU.

First the rows of the GGIK speed issue (solutions/s at N = 32 for 1 and for 64 goals per
call, N = 1024 for one goal), each measured three ways in the same process with the same
weights (the authors' architecture by default: nodes 64, MLPs 128, 5 layers):

- ``ours``: ``GGIK.sample_points`` (prior encoder + decoder), the sample graphs cut into
  the chunks this CPU measured fastest (``robossl_ggik.chunking``; ``chunks.py`` shows the
  sweep);
- ``fixed_16k``: the same with the earlier fixed chunk of 16,384 node pairs;
- ``edge_list``: the authors' formulation (``reference.py``: edge lists, per-edge
  concatenation, scatter-add) for both GNNs, every sample graph in one call as their
  release batches them; checked to give the same points.

Then, with ``--tables``, time vs the number of samples and vs DOF in four forms of the
decoder (``dense_dec`` one pass, ``chunked`` ours, ``loop_dec`` one call per sample,
``scatter_dec`` edge lists) and ``solve``, all of Algorithm 1 (prior, chunked decoder,
joint-angle recovery, FK, best-M selection). GFLOP/s is decoder FLOPs (torch's counter)
over the measured time, and its share of a 1024x1024 matmul measured in the same run.

  OMP_NUM_THREADS=1 .venv/bin/python plugins/ggik/benchmarks/sampling.py          # the issue's rows
  OMP_NUM_THREADS=1 .venv/bin/python plugins/ggik/benchmarks/sampling.py --tables # and the sweeps
  OMP_NUM_THREADS=1 .venv/bin/python plugins/ggik/benchmarks/sampling.py --quick  # a smoke run
  .venv/bin/python plugins/ggik/benchmarks/sampling.py --device cuda              # the GPU rows

On a GPU (``--device cuda``) the issue's rows gain Fig. 4.7's (1,000 samples for one goal;
the dissertation: about 25 ms on an RTX 8000), every call is timed to its last kernel, the
decoder takes every graph in one call (no chunks) and the peak is an 8192^2 fp32 matmul.
"""

from __future__ import annotations

import argparse
import copy
import os

import torch
from torch.utils.flop_counter import FlopCounterMode

from chunks import l2_rule_chunk
from reference import ScatterEGNN, scatter_egnn
from robossl.benchmarking import best_time, device_sync, matmul_peak
from robossl.evaluation import markdown_table
from robossl_ggik import graph as graphs
from robossl_ggik.graph import graph_batch
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import decoder_chunk, sample_solutions
from robossl_robots import robots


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


def build_model(args) -> GGIK:
    torch.manual_seed(0)
    return GGIK(hidden=args.hidden, mlp_hidden=args.mlp_hidden, num_layers=args.layers).eval()


def setup(robot, goals_n: int, args):
    model = build_model(args)
    gen = torch.Generator().manual_seed(0)
    goals = robot.fk(robot.sample(goals_n, gen))
    g = graph_batch(graphs.partial_graph(robot, goals))
    g = {k: v.float() if v.is_floating_point() else v for k, v in g.items()}
    return model, goals, g


@torch.no_grad()
def row(robot, n: int, args) -> dict:
    model, goals, g = setup(robot, args.goals, args)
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


ISSUE_ROWS = ((1, 32), (64, 32), (1, 1024))  # (goals per call, samples per goal)


def edge_list_model(model: GGIK) -> GGIK:
    """A copy of ``model`` whose prior encoder and decoder pass messages on edge lists."""
    ref = copy.deepcopy(model)
    ref.enc_partial, ref.decoder = ScatterEGNN(ref.enc_partial), ScatterEGNN(ref.decoder)
    return ref


@torch.no_grad()
def issue_row(robot, goals_n: int, n: int, args) -> dict:
    """Solutions/s of ours, the fixed chunk and the authors' formulation, same weights."""
    device = torch.device(args.device)
    model = build_model(args).to(device)
    ref = edge_list_model(model)
    goals = robot.fk(robot.sample(goals_n, torch.Generator().manual_seed(0)))
    g = graph_batch(graphs.partial_graph(robot, goals))
    g = {k: (v.float() if v.is_floating_point() else v).to(device) for k, v in g.items()}
    seeded = lambda: torch.Generator().manual_seed(1)  # noqa: E731
    ours, theirs = model.sample_points(g, n, seeded()), ref.sample_points(g, n, seeded(), 1 << 62)
    assert torch.allclose(ours, theirs, atol=1e-4), "edge-list reference disagrees"
    calls = {
        "ours": lambda: model.sample_points(g, n),
        "fixed_16k": lambda: model.sample_points(g, n, chunk_edges=1 << 14),
        "edge_list": lambda: ref.sample_points(g, n, chunk_edges=1 << 62),
    }
    out = {"goals": goals_n, "N": n}
    sync = device_sync(device)
    for _ in range(args.repeats):  # interleaved rounds, best of each
        for name, call in calls.items():
            out[name] = min(out.get(name, float("inf")), best_time(call, 1, warmup=1, sync=sync))
    with FlopCounterMode(display=False) as fc:
        model.sample_points(g, n)
    out["gflop"] = fc.get_total_flops() / 1e9
    return out


def print_issue_table(rows: list[dict], peak: float) -> None:
    table = []
    for r in rows:
        sols = {k: r["goals"] * r["N"] / r[k] for k in ("ours", "fixed_16k", "edge_list")}
        gflops = r["gflop"] / r["ours"]
        table.append(
            {
                "goals per call": str(r["goals"]),
                "N": str(r["N"]),
                **{f"{k} sol/s": f"{v:.0f}" for k, v in sols.items()},
                "ours / edge_list": f"{sols['ours'] / sols['edge_list']:.2f}x",
                "ours / fixed_16k": f"{sols['ours'] / sols['fixed_16k']:.2f}x",
                "ours ms per call": f"{1e3 * r['ours']:.1f}",
                "ours GFLOP/s": f"{gflops:.1f}",
                "share of peak": f"{100 * gflops / peak:.0f}%",
            }
        )
    print(markdown_table(table), end="")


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
    parser.add_argument("--hidden", type=int, default=64, help="node/message width")
    parser.add_argument("--mlp-hidden", type=int, default=128, help="MLP hidden width")
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--max-loop", type=int, default=64, help="largest N for the loop")
    parser.add_argument("--max-scatter", type=int, default=1024)
    parser.add_argument("--quick", action="store_true", help="a smoke run")
    parser.add_argument("--tables", action="store_true", help="also the N and DOF sweeps")
    parser.add_argument("--device", default="cpu", help="cpu, or cuda for the GPU rows")
    args = parser.parse_args()
    gpu = torch.device(args.device).type == "cuda"
    if gpu and not torch.cuda.is_available():
        parser.error(
            f"--device {args.device}: torch sees no CUDA device here "
            "(torch.cuda.is_available() is False); run it on a machine with a GPU, or leave "
            "--device out for the CPU rows"
        )
    if gpu and (args.tables or args.quick):
        parser.error("--tables and --quick are CPU sweeps; give them without --device cuda")
    torch.set_num_threads(args.threads)
    samples = [1, 4, 16, 64, 256, 1024]
    dofs = [6, 12, 18, 24, 30, 36]
    issue_rows = ISSUE_ROWS + (((1, 1000),) if gpu else ())  # Fig. 4.7: 1,000 samples
    if args.quick:
        samples, dofs, args.repeats, issue_rows = [1, 16], [6, 12], 1, ((1, 32), (4, 32))
    peak = matmul_peak(device=args.device)
    where = torch.cuda.get_device_name() if gpu else f"threads={args.threads}"
    chunks = (
        "one decoder call per row"
        if gpu
        else f"calibrated chunks of {decoder_chunk(build_model(args), robots.get('panda'))} "
        f"pairs (the L2 rule: {l2_rule_chunk(args.mlp_hidden)})"
    )
    print(
        f"{where} load={os.getloadavg()[0]:.1f} model=nodes {args.hidden}, "
        f"MLPs {args.mlp_hidden}, {args.layers} layers; matmul peak {peak:.1f} GFLOP/s; {chunks}"
    )
    panda = robots.get("panda")
    rows = [issue_row(panda, k, n, args) for k, n in issue_rows]
    # again after the rows: other jobs only lower it
    peak = max(peak, matmul_peak(device=args.device))
    print(f"\nPanda, the GGIK speed issue's rows (best of interleaved rounds; peak {peak:.1f}):\n")
    print_issue_table(rows, peak)
    if args.tables or args.quick:
        print(f"\nPanda (7 DOF), {args.goals} goal(s) per call, time vs samples N per goal:\n")
        print_table([row(panda, n, args) for n in samples], args.goals, peak)
        print("\nRandom robots (Algorithm 2), time vs DOF at N = 32:\n")
        print_table([row(robots.random(k, k), 32, args) for k in dofs], args.goals, peak)


if __name__ == "__main__":
    main()
