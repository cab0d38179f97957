"""GGIK training throughput on the CPU: ours beside the authors' formulation, same weights.

One optimiser step (forward, loss, backward, AdamW) of a Panda CVAE at the authors'
architecture (nodes and messages 64 wide, MLPs 128, 5 layers, a 16-component prior, a
128-draw Monte Carlo KL: their ``train.sh``), in three formulations of the same function:

- ``edge_list``: the authors' formulation. Every GNN passes messages on edge lists (gather,
  concatenate ``[h_i, h_j, d_ij]``, one linear map per edge, scatter-add; see
  ``reference.py``) and the KL's mixture log-density forms every draw-minus-component
  difference, ``(128, B, N, 16, 64)`` values;
- ``dense_direct_kl``: ours before the KL rewrite: dense complete-graph layers with the split
  first linear, the same direct mixture log-density;
- ``ours``: ``GGIK`` as shipped: the mixture log-density as one batched matmul per node
  (``MixturePrior.log_prob``);
- ``ours_authors_layout`` (only from ``authors/compare.py``): ``ours`` with
  ``model.layout=authors``, the authors' lifting MLPs, output MLPs and heads.

Each (formulation, batch) runs in a fresh process; its step memory is the rise of the
peak resident set over the set before the first step (the kernel's peak mark reset first,
``/proc/self/clear_refs``), so imports and data do not count. Rounds are interleaved and
the best of each kept (other jobs on a shared machine only add time). Printed per row:
problems/s, GFLOP per problem (torch's FLOP counter: matmuls), GFLOP/s and its share of a
1024x1024 fp32 matmul measured in the same process, step memory, the first step's time
(a compile, where compiled; then its memory includes the compiler's) and the speed-up over
``edge_list``. The three give the same loss (checked in float64 before timing).

    OMP_NUM_THREADS=1 .venv/bin/python plugins/ggik/benchmarks/training.py [--rounds 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from reference import ScatterEGNN
from robossl.benchmarking import best_time, matmul_peak
from robossl.evaluation import markdown_table
from robossl_ggik.model import GGIK, MixturePrior

FORMULATIONS = ("edge_list", "dense_direct_kl", "ours")
AUTHORS_LAYOUT = "ours_authors_layout"  # model.layout=authors: their lifts, outputs, heads
OURS_LOG_PROB = MixturePrior.log_prob
COMPILED = "ours_compiled"  # with --compile: the three GNNs through torch.compile
ARCHITECTURE = {"hidden": 64, "mlp_hidden": 128, "num_layers": 5}


def direct_log_prob(prior: MixturePrior, z: torch.Tensor) -> torch.Tensor:
    """The mixture log-density as the textbook writes it: every draw minus every mean."""
    diff = (z[..., None, :] - prior.mu) * torch.exp(-prior.log_std)
    comp = (-0.5 * diff**2 - prior.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    return torch.logsumexp(torch.log_softmax(prior.logits, -1) + comp, dim=-1)


def build(formulation: str, kl_samples: int, dtype: torch.dtype = torch.float32) -> GGIK:
    """A seeded model in ``formulation``; all share the same initial weights."""
    torch.manual_seed(0)
    layout = "authors" if formulation == AUTHORS_LAYOUT else "ours"
    model = GGIK(node_types="dissertation", kl_samples=kl_samples, layout=layout, **ARCHITECTURE)
    model = model.to(dtype)
    if formulation == "edge_list":
        for name in ("enc_partial", "enc_full", "decoder"):
            setattr(model, name, ScatterEGNN(getattr(model, name)))
    # Set for every build, so the float64 check compares each pair whatever the order.
    direct = formulation in ("edge_list", "dense_direct_kl")
    MixturePrior.log_prob = direct_log_prob if direct else OURS_LOG_PROB
    if formulation == COMPILED:
        for name in ("enc_partial", "enc_full", "decoder"):
            setattr(model, name, torch.compile(getattr(model, name)))
    return model


def panda_batch(batch: int, dtype: torch.dtype = torch.float32) -> dict[str, torch.Tensor]:
    from robossl_ggik.dataset import IKProblems

    dm = IKProblems(robots="panda", num_train=batch, num_val=0, batch_size=batch, seed=0)
    dm.setup()
    return dm.graphs(torch.arange(batch), dtype=dtype)


def loss_of(model: GGIK, g) -> torch.Tensor:
    out = model(g)
    return model.reconstruction(out["recon"], g).mean() + out["kl"].mean()


def check_same_loss(batch: int, kl_samples: int) -> None:
    """The three formulations give one loss in float64 (same weights, same noise)."""
    g = panda_batch(batch, torch.float64)
    ours = build("ours", kl_samples, torch.float64)
    torch.manual_seed(1)
    want = loss_of(ours, g)
    for formulation in ("edge_list", "dense_direct_kl"):
        model = build(formulation, kl_samples, torch.float64)
        torch.manual_seed(1)
        got = loss_of(model, g)
        assert torch.allclose(got, want, rtol=1e-10), f"{formulation}: {got} != {want}"


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        line = next(line for line in f if line.startswith(field + ":"))
    return int(line.split()[1])


def measure(formulation: str, batch: int, repeats: int, kl_samples: int) -> dict:
    """One row, in this process: throughput, FLOPs, matmul peak, peak RSS."""
    torch.set_num_threads(1)
    peak_before = matmul_peak()
    g = panda_batch(batch)
    model = build(formulation, kl_samples)
    opt = torch.optim.AdamW(model.parameters(), 3e-4)

    def step() -> None:
        loss = loss_of(model, g)
        opt.zero_grad()
        loss.backward()
        opt.step()

    rss_before = _status_kb("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # reset the peak-RSS mark (Linux)
    start = time.perf_counter()
    step()  # the first step also allocates AdamW's state (and compiles, where compiled)
    first_s = time.perf_counter() - start
    step_memory_mb = (_status_kb("VmHWM") - rss_before) / 1024
    with FlopCounterMode(display=False) as counter:
        step()
    seconds = best_time(step, repeats, warmup=1)
    peak = max(peak_before, matmul_peak())
    return {
        "problems_s": batch / seconds,
        "gflop_problem": counter.get_total_flops() / 1e9 / batch,
        "peak_gflops": peak,
        "step_mb": step_memory_mb,
        "first_s": first_s,
    }


def run_child(formulation: str, batch: int, repeats: int, kl_samples: int) -> dict:
    cmd = [sys.executable, __file__, "--child", formulation, str(batch), str(repeats)]
    cmd += ["--kl-samples", str(kl_samples)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (best kept)")
    parser.add_argument("--repeats", type=int, default=2, help="timed steps per process")
    parser.add_argument("--batches", type=int, nargs="+", default=[128, 64])
    parser.add_argument("--kl-samples", type=int, default=128, help="KL draws (authors: 128)")
    parser.add_argument("--quick", action="store_true", help="one round, batch 16")
    parser.add_argument(
        "--compile", action="store_true", help=f"add {COMPILED} (torch.compile, minutes)"
    )
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        formulation, batch, repeats = args.child
        print(json.dumps(measure(formulation, int(batch), int(repeats), args.kl_samples)))
        return
    if args.quick:
        args.rounds, args.repeats, args.batches = 1, 1, [16]
    check_same_loss(8, args.kl_samples)
    formulations = FORMULATIONS + ((COMPILED,) if args.compile else ())
    best: dict[tuple[str, int], dict] = {}
    for _ in range(args.rounds):
        for batch in args.batches:
            for formulation in formulations:
                row = run_child(formulation, batch, args.repeats, args.kl_samples)
                key = (formulation, batch)
                if key not in best or row["problems_s"] > best[key]["problems_s"]:
                    best[key] = row
    print(
        f"threads=1 load={os.getloadavg()[0]:.1f} rounds={args.rounds} "
        f"model=hidden {ARCHITECTURE['hidden']}, mlp {ARCHITECTURE['mlp_hidden']}, "
        f"{ARCHITECTURE['num_layers']} layers, {args.kl_samples}-draw KL (Panda)\n"
    )
    rows = []
    for batch in args.batches:
        base = best[("edge_list", batch)]["problems_s"]
        for formulation in formulations:
            r = best[(formulation, batch)]
            gflops = r["problems_s"] * r["gflop_problem"]
            rows.append(
                {
                    "formulation": formulation,
                    "batch": str(batch),
                    "problems/s": f"{r['problems_s']:.1f}",
                    "GFLOP/problem": f"{r['gflop_problem']:.3f}",
                    "GFLOP/s": f"{gflops:.1f}",
                    "matmul peak": f"{r['peak_gflops']:.0f}",
                    "share of peak": f"{100 * gflops / r['peak_gflops']:.0f}%",
                    "step memory": f"{r['step_mb']:.0f} MB",
                    "first step": f"{r['first_s']:.1f} s",
                    "vs edge_list": f"{r['problems_s'] / base:.2f}x",
                }
            )
    print(markdown_table(rows), end="")


if __name__ == "__main__":
    main()
