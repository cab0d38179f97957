"""Batched Kalman filter + RTS smoother vs a per-sequence loop, on identical data.

``filter_smooth`` batches over sequences and loops over time only. The baseline calls it once
per sequence (batch of one), which is how a per-sequence implementation spends its time. Both
see the same time-varying systems; the script checks they agree before timing.

    .venv/bin/python plugins/ssm/benchmarks/filter.py [--sequences 64] [--steps 32] [--threads 1]

On a shared 2-core machine two intra-op threads made these tiny batched matmuls ~20x slower
(each op waits for a descheduled thread), hence one thread by default.
"""

from __future__ import annotations

import argparse

import torch

from robossl.benchmarking import best_time
from robossl_ssm.lgssm import filter_smooth


def make_batch(N: int, T: int, n: int, l: int, m: int, seed: int = 0) -> dict:
    """Random stable time-varying systems, float32, with the pendulum model's noise levels."""
    g = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.randn(*s, generator=g)  # noqa: E731
    return dict(
        y=r(N, T, l),
        u=r(N, T, m),
        A=torch.eye(n) + 0.05 * r(N, T, n, n),
        B=0.1 * r(N, T, n, m),
        C=r(N, T, l, n),
        Q=0.08 * torch.eye(n),
        R=torch.eye(l).expand(N, T, l, l),
        mu0=torch.zeros(N, n),
        P0=(20.0 * torch.eye(n)).expand(N, n, n),
    )


PER_SEQUENCE = ("y", "u", "A", "B", "C", "R", "mu0", "P0")


def sequence(batch: dict, i: int) -> dict:
    """Sequence ``i`` of the batch, as a batch of one."""
    return {k: (v[i : i + 1] if k in PER_SEQUENCE else v) for k, v in batch.items()}


def one_by_one(batch: dict, fn=None) -> list:
    """The baseline: one call per sequence (``filter_smooth`` unless ``fn`` is given)."""
    fn = fn or (lambda b: filter_smooth(**b))
    return [fn(sequence(batch, i)) for i in range(batch["y"].shape[0])]


def forward_backward(batch: dict) -> None:
    """Forward and a backward pass through the smoother, as in training."""
    leaves = {k: batch[k].clone().requires_grad_(True) for k in ("y", "A", "C")}
    res = filter_smooth(**{**batch, **leaves})
    (res.smoothed_mean.square().sum() + res.smoothed_cov.sum()).backward()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=64)
    parser.add_argument("--steps", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch intra-op threads (1: these small ops lose to thread hand-offs otherwise)",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    N, T = args.sequences, args.steps
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, float32, "
        f"N={N} sequences x T={T} steps, best of {args.repeats}"
    )
    cols = ("system (n, l, m)", "pass", "batched seq/s", "loop seq/s", "speed-up")
    header = f"{cols[0]:<24}{cols[1]:<16}{cols[2]:>14}{cols[3]:>12}{cols[4]:>10}"
    print(header)
    print("-" * len(header))
    systems = {
        "pendulum (3, 2, 1)": (3, 2, 1),
        "reacher (10, 4, 2)": (10, 4, 2),
        "multimodal (16, 16, 2)": (16, 16, 2),
    }
    for name, (n, l, m) in systems.items():
        batch = make_batch(N, T, n, l, m)
        batched, looped = filter_smooth(**batch), one_by_one(batch)
        loop_mean = torch.cat([r.smoothed_mean for r in looped])
        torch.testing.assert_close(batched.smoothed_mean, loop_mean, rtol=1e-4, atol=1e-4)
        rows = {
            "filter+smooth": (lambda b: filter_smooth(**b), one_by_one),
            "fwd+backward": (forward_backward, lambda b: one_by_one(b, forward_backward)),
        }
        for label, (fast, slow) in rows.items():
            t_fast = best_time(lambda f=fast, b=batch: f(b), args.repeats)
            t_slow = best_time(lambda f=slow, b=batch: f(b), args.repeats)
            print(
                f"{name:<24}{label:<16}{N / t_fast:>14.0f}{N / t_slow:>12.0f}"
                f"{t_slow / t_fast:>9.1f}x"
            )


if __name__ == "__main__":
    main()
