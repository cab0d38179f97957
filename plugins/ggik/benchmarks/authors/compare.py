"""GGIK against the authors' own code: the speed issue's table, three sides in one run.

Each row is measured four ways in interleaved rounds (best of each kept: other jobs on a
shared machine only add time), one thread:

- ``authors``: their code in the environment ``setup_env.sh`` built (``authors_side.py``:
  ``forward_eval`` + ``batchIKmultiDOF``; their ``forward`` + ``loss`` + AdamW with their
  128-draw Monte Carlo KL), their ``train.sh`` model (1,366,242 parameters);
- ``edge_list``: our re-implementation of their formulation on our weights
  (``../reference.py``: edge lists, per-edge concatenation, scatter-add, the textbook
  mixture log-density), what ``sampling.py`` and ``training.py`` compare against;
- ``ours``: ``GGIK`` at the authors' widths (nodes 64, MLPs 128, 5 layers, 991,679
  parameters; 128-draw KL): ``sample_configurations`` (partial graphs, prior, decoder in
  this CPU's calibrated chunks, joint recovery) and ``training.py``'s step;
- ``ours_authors_layout``: the same with ``model.layout=authors`` (their lifting MLPs,
  output MLPs and branched heads on our dense layers: 1,366,242 parameters, their count),
  so that the authors' code and ours are also compared on one network function.

One process per side and round measures the training batches first (the first, batch 128,
measured for step memory before anything else grew) and then the sampling rows.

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
SIDES = ("authors", "edge_list", "ours", "ours_authors_layout")


def _json_of(cmd: list[str]) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(side: str, rows: list[str], batches: list[int], repeats: int, authors_python: str):
    """One round of one side in a fresh process: training batches first, then sampling."""
    opts = ["--batches", *map(str, batches), "--rows", *rows, "--repeats", str(repeats)]
    if side == "authors":
        return _json_of([authors_python, str(HERE / "authors_side.py"), "all", *opts])
    return _json_of([sys.executable, __file__, "--child", side, *opts])


# ------------------------------------------------------------- our three sides, in children
def our_sampling(side: str, rows: list[str], repeats: int) -> dict:
    import torch

    from robossl.benchmarking import best_time
    from robossl_ggik.model import GGIK
    from robossl_ggik.sampling import decoder_chunk, sample_configurations
    from robossl_robots import robots
    from sampling import edge_list_model

    torch.manual_seed(0)
    layout = "authors" if side == "ours_authors_layout" else "ours"
    model = GGIK(hidden=64, mlp_hidden=128, num_layers=5, layout=layout).eval()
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
    """``training.py``'s optimiser step (128-draw KL) and its step memory, as it measures."""
    import torch

    import training
    from robossl.benchmarking import best_time

    g = training.panda_batch(batch)
    model = training.build(side, kl_samples=128)
    opt = torch.optim.AdamW(model.parameters(), 3e-4)

    def step() -> None:
        loss = training.loss_of(model, g)
        opt.zero_grad()
        loss.backward()
        opt.step()

    rss_before = training._status_kb("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # reset the peak-RSS mark (Linux)
    step()  # the first step also allocates AdamW's state
    step_mb = (training._status_kb("VmHWM") - rss_before) / 1024
    return {"problems_s": batch / best_time(step, repeats, warmup=0), "step_mb": step_mb}


def child(side: str, batches: list[int], rows: list[str], repeats: int) -> dict:
    import torch

    torch.set_num_threads(1)
    out = {f"train {b}": our_training(side, b, repeats) for b in batches}
    out.update(our_sampling(side, rows, repeats))
    return out


# ------------------------------------------------------------------------- the table
def table(best: dict, rows: list[str], batches: list[int], sides: list[str]) -> str:
    from robossl.evaluation import markdown_table

    wanted = [(o, "authors") for o in sides if o.startswith("ours")]
    wanted += [("ours", "edge_list"), ("ours_authors_layout", "ours")]
    ratios = [(a, b) for a, b in wanted if a in sides and b in sides]
    out = []

    def add(name: str, values: dict, unit: str, fmt: str) -> None:
        cells = {"row": name, **{s: f"{values[s]:{fmt}}" for s in sides}}
        cells.update({f"{a} / {b}": f"{values[a] / values[b]:.2f}x" for a, b in ratios})
        out.append({**cells, "unit": unit})

    for row in rows:
        goals_n, n = (int(v) for v in row.split("x"))
        sols = {s: goals_n * n / best[(s, "sample")][row] for s in sides}
        add(f"sampling N={n}, {goals_n} goal{'s' if goals_n > 1 else ''}", sols, "sol/s", ".0f")
    for b in batches:
        rates = {s: best[(s, "train", b)]["problems_s"] for s in sides}
        add(f"training, batch {b}", rates, "problems/s", ".1f")
    b = max(batches)
    memory = {s: best[(s, "train", b)]["step_mb"] for s in sides}
    add(f"training step memory, batch {b}", memory, "MB", ",.0f")
    return markdown_table(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--authors-python", default="/tmp/ggik-authors/bin/python")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=1, help="timed calls per process")
    parser.add_argument("--quick", action="store_true", help="one round, small rows")
    parser.add_argument("--sides", nargs="+", choices=SIDES, default=list(SIDES))
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--batches", nargs="+", type=int, default=list(BATCHES))
    parser.add_argument("--rows", nargs="+", default=list(SAMPLE_ROWS))
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.batches, args.rows, args.repeats)))
        return
    if "authors" in args.sides and not Path(args.authors_python).is_file():
        parser.error(
            f"--authors-python {args.authors_python}: no such interpreter. Build the authors' "
            "environment first: bash plugins/ggik/benchmarks/authors/setup_env.sh "
            f"{Path(args.authors_python).parent.parent}"
        )
    rows, batches, rounds = args.rows, sorted(args.batches, reverse=True), args.rounds
    if args.quick:
        rows, batches, rounds = ["1x8", "4x8"], [8], 1
    best: dict = {}
    params: dict = {}
    for r in range(rounds):
        for side in args.sides:
            got = run(side, rows, batches, args.repeats, args.authors_python)
            params[side] = got["parameters"]
            key = (side, "sample")
            old = best.get(key, {})
            best[key] = {k: min(got[k], old.get(k, float("inf"))) for k in rows}
            for b in batches:
                key, new, old = (side, "train", b), got[f"train {b}"], best.get((side, "train", b))
                best[key] = (
                    new
                    if old is None
                    else {
                        "problems_s": max(new["problems_s"], old["problems_s"]),
                        "step_mb": min(new["step_mb"], old["step_mb"]),
                    }
                )
        report(best, rows, batches, args.sides, params, f"{r + 1} of {rounds}")


def report(best, rows, batches, sides, params, rounds: str) -> None:
    """The table so far (after every round: a run cut short still leaves its rounds)."""
    from robossl_ggik import chunking

    print(
        f"\ncpu={chunking.cpu_model()} L2={chunking.l2_cache_bytes() >> 10} KiB threads=1 "
        f"rounds={rounds} load={os.getloadavg()[0]:.1f}; parameters: "
        + ", ".join(f"{s} {params[s]:,}" for s in sides)
        + "\n"
    )
    print(table(best, rows, batches, sides), end="", flush=True)


if __name__ == "__main__":
    main()
