"""The decoder chunk on this CPU: a sweep of chunk sizes, the calibrated choice, the old rule.

For each row of the GGIK speed issue (N = 32 samples for 1 and for 64 goals, N = 1024 for
one goal; Panda, the authors' widths: nodes 64, MLPs 128, 5 layers, random weights),
``GGIK.sample_points`` (prior encoder + decoder) is timed at every chunk size of the
sweep, in interleaved rounds after one warm-up call per row (best of each), one thread. Beside them:

- ``calibrated``: the chunk ``solve`` uses here (``robossl_ggik.chunking``: read from this
  machine's calibration file, measured now if it has none for this width);
- ``l2_rule``: the rule it replaced, one ``(pairs, MLP width)`` float32 tensor in half the
  per-core L2 (512 pairs on a 512 KiB L2, 2,048 on a 2 MiB one).

The last line per row says whether the calibrated chunk is the fastest of the sweep (the
same graphs per pass as the fastest size), and its speed against the fastest and against
the L2 rule. Chunks are in node pairs; a pass
takes at least one graph (a Panda graph is 18^2 = 324 pairs), so sizes below 648 pairs
all decode one graph per pass.

  OMP_NUM_THREADS=1 .venv/bin/python plugins/ggik/benchmarks/chunks.py [--rounds 3] [--quick]
"""

from __future__ import annotations

import argparse
import os

import torch

from robossl.benchmarking import best_time
from robossl.evaluation import markdown_table
from robossl_ggik import chunking
from robossl_ggik.graph import graph_batch, partial_graph
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import decoder_chunk
from robossl_robots import robots

ROWS = ((1, 32), (64, 32), (1, 1024))  # (goals per call, samples per goal)


def l2_rule_chunk(width: int, dtype_bytes: int = 4) -> int:
    """The replaced rule: node pairs whose ``(pairs, width)`` tensor fills half the L2."""
    return max(1, chunking.l2_cache_bytes() // 2 // (width * dtype_bytes))


def per_pass(chunk: int, nodes: int = 18) -> int:
    """Panda graphs one decoder pass takes at ``chunk`` node pairs (at least one)."""
    return max(1, chunk // (nodes * nodes))


def sweep_row(model, robot, goals_n: int, n: int, chunks: list[int], rounds: int) -> dict:
    """Seconds per call of ``sample_points`` at each chunk, best of interleaved rounds."""
    goals = robot.fk(robot.sample(goals_n, torch.Generator().manual_seed(0)))
    g = graph_batch(partial_graph(robot, goals))
    g = {k: v.float() if v.is_floating_point() else v for k, v in g.items()}
    best: dict[int, float] = {}
    with torch.no_grad():
        model.sample_points(g, n, chunk_edges=chunks[0])  # one warm-up per row
        for _ in range(rounds):
            for c in chunks:
                t = best_time(lambda c=c: model.sample_points(g, n, chunk_edges=c), 1, warmup=0)
                best[c] = min(best.get(c, float("inf")), t)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hidden", type=int, default=64)
    parser.add_argument("--mlp-hidden", type=int, default=128)
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="one round, small rows")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = GGIK(hidden=args.hidden, mlp_hidden=args.mlp_hidden, num_layers=args.layers).eval()
    panda = robots.get("panda")
    rows = ((1, 8), (4, 8)) if args.quick else ROWS
    rounds = 1 if args.quick else args.rounds
    calibrated = decoder_chunk(model, panda)
    rule = l2_rule_chunk(args.mlp_hidden)
    chunks = sorted(set(chunking.CANDIDATES) | {calibrated, rule})
    print(
        f"cpu={chunking.cpu_model()} L2={chunking.l2_cache_bytes() >> 10} KiB "
        f"threads={torch.get_num_threads()} load={os.getloadavg()[0]:.1f}; model=nodes "
        f"{args.hidden}, MLPs {args.mlp_hidden}, {args.layers} layers; calibrated chunk "
        f"{calibrated} pairs (file {chunking.calibration_file()}), L2 rule {rule} pairs; "
        f"{rounds} interleaved rounds\n"
    )
    table, verdicts = [], []
    for goals_n, n in rows:
        best = sweep_row(model, panda, goals_n, n, chunks, rounds)
        sols = {c: goals_n * n / t for c, t in best.items()}
        fastest = max(sols, key=sols.get)
        same = per_pass(calibrated) == per_pass(fastest)
        row = {"goals": str(goals_n), "N": str(n)}
        for c in chunks:
            tags = [t for t, v in (("cal", calibrated), ("L2", rule)) if v == c]
            row[f"{c}{' (' + '+'.join(tags) + ')' if tags else ''}"] = f"{sols[c]:.0f}"
        table.append(row)
        verdicts.append(
            f"- goals {goals_n}, N {n}: fastest {fastest} pairs ({sols[fastest]:.0f} sol/s); "
            f"calibrated {calibrated} is the fastest: {'yes' if same else 'no'} "
            f"({sols[calibrated] / sols[fastest]:.2f}x the fastest, "
            f"{sols[calibrated] / sols[rule]:.2f}x the L2 rule)"
        )
    print("solutions/s of `sample_points` per chunk (node pairs):\n")
    print(markdown_table(table), end="")
    print("\n" + "\n".join(verdicts))


if __name__ == "__main__":
    main()
