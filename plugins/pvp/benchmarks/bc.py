"""PvP BC policy on one CPU thread: training samples/s beside a matmul peak; act latency.

Measured in one process, on the real :class:`robossl_pvp.policy.BCPolicy` at the
dissertation's size (ResNet18 width 64 on the current and three previous 128x128 RGB wrist
frames stacked into 12 channels, MLP 1024-1024, 5-mode GMM head and the deterministic
Gaussian head):

- **training**: one optimiser step exactly as Lightning's automatic optimisation runs it
  (``training_step`` -> ``zero_grad`` -> ``backward`` -> ``step`` of the optimiser that
  ``configure_optimizers`` returns), best of ``--repeats``; its FLOPs counted with
  ``FlopCounterMode`` (convolutions and matmuls, forward and backward; BatchNorm, pooling,
  activations and Adam's element-wise updates are work it does not count), the GFLOP/s
  that gives and its share of a 1024x1024 fp32 matmul peak timed in the same run;
- **where the step goes**: self time by operator class in one profiled step, and each
  ResNet stage's 3x3 convolution (and the 12-channel stem) timed alone, forward + backward,
  at the batch's shapes: the rate the convolutions reach by themselves at each spatial size;
- **latency**: one observation -> action as the placing evaluator calls it
  (``model.act(stack.push(frame))`` then ``.cpu().numpy()``, eval mode, batch 1, no grad),
  median and best of ``--latency-steps``.

The batches are synthetic tensors of the dataset's shapes and dtypes (frames float32 in
[0, 1], actions float32 inside the action range the policy normalises with): the time of a
step does not depend on pixel values, and no demos need collecting first. ``self.log`` in
``training_step`` returns at once without a Trainer; its cost inside one is small beside a
step of seconds.

    OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python plugins/pvp/benchmarks/bc.py [--batch 32]
    OMP_NUM_THREADS=1 .venv/bin/python plugins/pvp/benchmarks/bc.py --quick   # a smoke run, seconds
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings

import numpy as np
import torch
from torch import nn
from torch.profiler import profile
from torch.utils.flop_counter import FlopCounterMode

from robossl.benchmarking import best_time, matmul_peak
from robossl.evaluation import markdown_table
from robossl_pvp.policy import ACTION_DIM, NUM_FRAMES, BCPolicy, FrameStack

HEADS = ("gmm", "gaussian")


def make_policy(head: str, width: int) -> BCPolicy:
    """A freshly initialised policy with the action range [-1, 1] in every dimension."""
    torch.manual_seed(0)
    policy = BCPolicy(head=head, width=width)
    policy.set_action_stats(-np.ones(ACTION_DIM), np.ones(ACTION_DIM))
    return policy


def synthetic_batch(batch: int, size: int) -> dict[str, torch.Tensor]:
    """A batch as ``PvPDemos`` yields it: ``frames (B, 12, S, S)`` and raw ``action (B, 7)``."""
    gen = torch.Generator().manual_seed(0)
    return {
        "frames": torch.rand(batch, 3 * NUM_FRAMES, size, size, generator=gen),
        "action": torch.rand(batch, ACTION_DIM, generator=gen) * 2 - 1,
    }


def train_step(policy: BCPolicy, batch: dict[str, torch.Tensor]):
    """The callable of one optimiser step, in Lightning's automatic-optimisation order."""
    optimizer = policy.configure_optimizers()
    policy.train()

    def step() -> None:
        loss = policy.training_step(batch, 0)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    return step


def flops(fn) -> float:
    """GFLOP of one call of ``fn`` as ``FlopCounterMode`` counts them."""
    with FlopCounterMode(display=False) as counter:
        fn()
    return counter.get_total_flops() / 1e9


def breakdown(step) -> dict[str, float]:
    """Share of one profiled step's self CPU time by operator class."""
    with profile() as prof:
        step()
    classes = {"conv": 0.0, "batchnorm": 0.0, "maxpool": 0.0, "Adam step": 0.0}
    total = 0.0
    for event in prof.key_averages():
        total += event.self_cpu_time_total
        if "convolution" in event.key:
            classes["conv"] += event.self_cpu_time_total
        elif "batch_norm" in event.key:
            classes["batchnorm"] += event.self_cpu_time_total
        elif "max_pool" in event.key:
            classes["maxpool"] += event.self_cpu_time_total
        elif event.key.startswith("Optimizer.step"):
            classes["Adam step"] += event.cpu_time_total  # its element-wise ops, all inside
    classes["other"] = total - sum(classes.values())
    return {k: v / total for k, v in classes.items()}


def conv_rates(batch: int, size: int, width: int, repeats: int) -> list[tuple[str, float, float]]:
    """GFLOP and seconds of forward + backward of the stem and of one 3x3 conv per stage, alone.

    The stem is also timed with 16 input channels: if 16 costs what 12 does, the kernel pads
    the 12 stacked channels to its vector block, and the stem's low rate is that padding.
    """
    torch.manual_seed(0)
    shapes = [(f"stem 7x7 {c}->{width} @ {size // 2}", c, width, 7, 2, size) for c in (12, 16)]
    side = size // 4  # after the stride-2 stem and the stride-2 max pool
    for i in range(4):
        c = width * 2**i
        shapes.append((f"stage {i + 1} 3x3 {c}->{c} @ {side}", c, c, 3, 1, side))
        side //= 2
    rows = []
    for name, cin, cout, k, stride, s in shapes:
        conv = nn.Conv2d(cin, cout, k, stride, k // 2, bias=False)
        # the stem's input needs no gradient in the network, a stage's does
        x = torch.rand(batch, cin, s, s, requires_grad=name.startswith("stage"))

        def run(conv=conv, x=x) -> None:
            conv(x).sum().backward()

        rows.append((name, flops(run), best_time(run, repeats, warmup=1)))
    return rows


def latency(policy: BCPolicy, size: int, steps: int) -> tuple[float, float, float]:
    """Median and best ms of one evaluator policy call, and the GFLOP of one call."""
    gen = np.random.default_rng(0)
    frames = gen.integers(0, 256, (steps + 5, size, size, 3), dtype=np.uint8)
    stack = FrameStack()

    def call(frame: np.ndarray) -> np.ndarray:
        return policy.act(stack.push(frame)).detach().cpu().numpy()

    for frame in frames[:4]:  # warm-up; fills the stack as a rollout's first steps do
        call(frame)
    gflop = flops(lambda: call(frames[4]))
    times = []
    for frame in frames[5:]:
        start = time.perf_counter()
        call(frame)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times), 1e3 * min(times), gflop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=32, help="training batch (paper config)")
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--width", type=int, default=64, help="ResNet18 first-stage channels")
    parser.add_argument("--repeats", type=int, default=8, help="timed training steps (best)")
    parser.add_argument("--latency-steps", type=int, default=50)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    args = parser.parse_args()
    if args.quick:
        args.batch, args.image_size, args.width = 4, 64, 8
        args.repeats, args.latency_steps = 1, 5
    for name in ("batch", "image_size", "width", "repeats", "latency_steps", "threads"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    if args.image_size < 32:
        parser.error("--image-size must be >= 32 (the ResNet downsamples by 32)")
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", message=r"You are trying to `self\.log\(\)`")
    started = time.perf_counter()

    load_start = os.getloadavg()[0]
    peaks = [matmul_peak(30)]
    batch = synthetic_batch(args.batch, args.image_size)
    train, steps = [], {}
    for head in HEADS:
        step = steps[head] = train_step(make_policy(head, args.width), batch)
        gflop = flops(step)  # also the warm-up step
        train.append((head, gflop, best_time(step, args.repeats)))
    shares = breakdown(steps["gmm"])
    convs = conv_rates(args.batch, args.image_size, args.width, args.repeats)
    latencies = [
        (head, *latency(make_policy(head, args.width), args.image_size, args.latency_steps))
        for head in HEADS
    ]
    peaks.append(matmul_peak(30))
    peak = max(peaks)  # another job on the core only ever lowers a measurement

    print(
        f"threads={torch.get_num_threads()} load={load_start:.2f} -> {os.getloadavg()[0]:.2f} "
        f"batch={args.batch} frames={3 * NUM_FRAMES}x{args.image_size}x{args.image_size} "
        f"width={args.width}; 1024^2 fp32 matmul {peaks[0]:.1f} GFLOP/s at the start, "
        f"{peaks[1]:.1f} at the end: peak {peak:.1f}"
    )
    print("\nTraining step (training_step + zero_grad + backward + Adam step):\n")
    rows = []
    for head, gflop, seconds in train:
        rate = gflop / seconds
        rows.append(
            {
                "head": head,
                "batch": str(args.batch),
                "ms/step": f"{1e3 * seconds:.0f}",
                "samples/s": f"{args.batch / seconds:.1f}",
                "GFLOP/step": f"{gflop:.1f}",
                "GFLOP/s": f"{rate:.1f}",
                "of matmul peak": f"{100 * rate / peak:.0f}%",
            }
        )
    print(markdown_table(rows), end="")

    print("\nSelf CPU time of one profiled gmm step by operator class:\n")
    print(markdown_table([{k: f"{100 * v:.0f}%" for k, v in shares.items()}]), end="")

    print(f"\nEach convolution alone, forward + backward, batch {args.batch}:\n")
    rows = []
    for name, gflop, seconds in convs:
        rate = gflop / seconds
        rows.append(
            {
                "layer (channels @ output side)": name,
                "GFLOP": f"{gflop:.2f}",
                "ms": f"{1e3 * seconds:.1f}",
                "GFLOP/s": f"{rate:.1f}",
                "of matmul peak": f"{100 * rate / peak:.0f}%",
            }
        )
    print(markdown_table(rows), end="")

    print(f"\nPolicy step latency (evaluator call, batch 1, {args.latency_steps} calls):\n")
    rows = [
        {
            "head": head,
            "median ms": f"{median:.1f}",
            "best ms": f"{best:.1f}",
            "GFLOP/call": f"{gflop:.2f}",
            "GFLOP/s at best": f"{gflop / best * 1e3:.1f}",
        }
        for head, median, best, gflop in latencies
    ]
    print(markdown_table(rows), end="")
    print(f"\ntotal {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
