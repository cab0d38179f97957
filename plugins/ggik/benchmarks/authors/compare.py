"""GGIK against the authors' own code: the speed issue's table, three sides in one run.

Each row is measured three ways, every (side, row) in a fresh process, in interleaved
rounds (best of each kept: other jobs on a shared machine only add time), one thread:

- ``authors``: their code in the environment ``setup_env.sh`` built (``authors_side.py``:
  ``forward_eval`` + ``batchIKmultiDOF``; their ``forward`` + ``loss`` + AdamW with their
  128-draw Monte Carlo KL), their ``train.sh`` model (1,366,242 parameters);
- ``edge_list``: our re-implementation of their formulation on our weights
  (``../reference.py``: edge lists, per-edge concatenation, scatter-add, the textbook
  mixture log-density), what ``sampling.py`` and ``training.py`` compare against;
- ``ours``: ``GGIK`` at the authors' widths (nodes 64, MLPs 128, 5 layers, 991,679
  parameters; 128-draw KL): ``sample_configurations`` (partial graphs, prior, decoder in
  this CPU's calibrated chunks, joint recovery) and ``training.py``'s step.

Rows: sampling N = 32 for one goal and for 64 goals, N = 1,024 for one goal (solutions/s);
training steps at batch 64 and 128 (problems/s); the step memory at batch 128 (the rise
of the peak resident set during the first step, AdamW's state included).

    bash plugins/ggik/benchmarks/authors/setup_env.sh /tmp/ggik-authors
    OMP_NUM_THREADS=1 .venv/bin/python plugins/ggik/benchmarks/authors/compare.py \\
        --authors-python /tmp/ggik-authors/bin/python [--rounds 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # training.py, sampling.py, reference.py

SAMPLE_ROWS = ("1x32", "64x32", "1x1024")
BATCHES = (64, 128)
SIDES = ("authors", "edge_list", "ours")


def _json_of(cmd: list[str]) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(side: str, what: str, arg: str, args) -> dict:
    """One (side, measurement) in a fresh process."""
    if side == "authors":
        cmd = [args.authors_python, str(HERE / "authors_side.py"), what]
        cmd += [arg] if what == "train" else ["--rows", *arg.split(",")]
    else:
        cmd = [sys.executable, __file__, "--child", side, what, arg]
    return _json_of(cmd + ["--repeats", str(args.repeats)])


# ------------------------------------------------------------- our two sides, in children
def our_sampling(side: str, rows: list[str], repeats: int) -> dict:
    import torch

    from robossl.benchmarking import best_time
    from robossl_ggik.model import GGIK
    from robossl_ggik.sampling import decoder_chunk, sample_configurations
    from robossl_robots import robots
    from sampling import edge_list_model

    torch.manual_seed(0)
    model = GGIK(hidden=64, mlp_hidden=128, num_layers=5).eval()
    panda = robots.get("panda")
    chunk = decoder_chunk(model, panda)  # calibrated (read back, or measured now)
    if side == "edge_list":
        model, chunk = edge_list_model(model), 1 << 62  # every graph in one call, as theirs
    out = {"parameters": sum(p.numel() for p in model.parameters()), "chunk_edges": chunk}
    for row in rows:
        goals_n, n = (int(v) for v in row.split("x"))
        goals = panda.fk(panda.sample(goals_n, torch.Generator().manual_seed(0)))
        out[row] = best_time(
            lambda goals=goals, n=n: sample_configurations(
                model, panda, goals, n, chunk_edges=chunk
            ),
            repeats,
            warmup=1,
        )
    return out


def our_training(side: str, batch: int, repeats: int) -> dict:
    import training

    r = training.measure(side, batch, repeats, kl_samples=128)
    return {"problems_s": r["problems_s"], "step_mb": r["step_mb"]}


def child(side: str, what: str, arg: str, repeats: int) -> dict:
    import torch

    torch.set_num_threads(1)
    if what == "sample":
        return our_sampling(side, arg.split(","), repeats)
    return our_training(side, int(arg), repeats)


# ------------------------------------------------------------------------- the table
def table(best: dict, rows: list[str], batches: list[int]) -> str:
    from robossl.evaluation import markdown_table

    out = []

    def add(name, values, unit, fmt, higher_is_better=True):
        a, e, o = values
        cells = {
            "row": name,
            "authors": f"{a:{fmt}}",
            "edge_list (ours, their formulation)": f"{e:{fmt}}",
        }
        cells["ours"] = f"{o:{fmt}}"
        cells["ours / authors"] = f"{o / a:.2f}x"
        cells["ours / edge_list"] = f"{o / e:.2f}x"
        cells["unit"] = unit
        out.append(cells)

    for row in rows:
        goals_n, n = (int(v) for v in row.split("x"))
        sols = [goals_n * n / best[(s, "sample")][row] for s in SIDES]
        add(f"sampling N={n}, {goals_n} goal{'s' if goals_n > 1 else ''}", sols, "sol/s", ".0f")
    for b in batches:
        add(
            f"training, batch {b}",
            [best[(s, "train", b)]["problems_s"] for s in SIDES],
            "problems/s",
            ".1f",
        )
    b = max(batches)
    add(
        f"training step memory, batch {b}",
        [best[(s, "train", b)]["step_mb"] for s in SIDES],
        "MB (lower is better)",
        ",.0f",
    )
    return markdown_table(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--authors-python", default="/tmp/ggik-authors/bin/python")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=1, help="timed calls per process")
    parser.add_argument("--quick", action="store_true", help="one round, small rows")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(*args.child, args.repeats)))
        return
    if not Path(args.authors_python).is_file():
        parser.error(
            f"--authors-python {args.authors_python}: no such interpreter. Build the authors' "
            "environment first: bash plugins/ggik/benchmarks/authors/setup_env.sh "
            f"{Path(args.authors_python).parent.parent}"
        )
    rows, batches, rounds = list(SAMPLE_ROWS), list(BATCHES), args.rounds
    if args.quick:
        rows, batches, rounds = ["1x8", "4x8"], [8], 1
    best: dict = {}
    params: dict = {}
    for r in range(rounds):
        for side in SIDES:
            got = run(side, "sample", ",".join(rows), args)
            params[side] = got.get("parameters")
            key = (side, "sample")
            best[key] = {
                k: min(v, best.get(key, {}).get(k, float("inf")))
                for k, v in got.items()
                if k in rows
            }
            for b in batches:
                got = run(side, "train", str(b), args)
                key = (side, "train", b)
                old = best.get(key)
                best[key] = {
                    "problems_s": max(got["problems_s"], old["problems_s"] if old else 0.0),
                    "step_mb": min(got["step_mb"], old["step_mb"] if old else float("inf")),
                }
        print(f"round {r + 1}/{rounds} done, load {os.getloadavg()[0]:.1f}", file=sys.stderr)
    from robossl_ggik import chunking

    print(
        f"cpu={chunking.cpu_model()} L2={chunking.l2_cache_bytes() >> 10} KiB threads=1 "
        f"rounds={rounds} load={os.getloadavg()[0]:.1f}; parameters: "
        + ", ".join(f"{s} {params[s]:,}" for s in SIDES)
        + "\n"
    )
    print(table(best, rows, batches), end="")


if __name__ == "__main__":
    main()
