"""How fast ``photobot.dense`` trains and renders here, to size ``experiment=photobot/dense``.

Renders ``--scenes`` random scenes x ``--views`` arm poses (the cost of ``photobot.views``'
cache), then times ``--steps`` training steps of the model on them (batch of view pairs,
one thread), beside the same network's forward pass alone as the baseline. Prints CPU and
wall seconds: on a shared machine wall time is what a run costs, CPU time what it uses.

    python plugins/photobot/benchmarks/dense_throughput.py --scenes 2 --steps 10
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=2)
    parser.add_argument("--views", type=int, default=5)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--batch-size", type=int, default=4)
    parser.add_argument("--width", type=int, default=32)
    args = parser.parse_args()
    torch.set_num_threads(1)
    from robossl_photobot.dense.loss import pixelwise_contrastive_loss
    from robossl_photobot.dense.model import DenseModel
    from robossl_photobot.dense.pairs import sample_pixel_pairs
    from robossl_photobot.dense.views import render_scene_views

    wall, cpu = time.perf_counter(), time.process_time()
    views = render_scene_views(args.scenes, args.views, seed=12345)
    per_wall = (time.perf_counter() - wall) / args.scenes
    per_cpu = (time.process_time() - cpu) / args.scenes
    print(f"render: {per_wall:.1f} s wall, {per_cpu:.1f} s CPU per scene of {args.views} views")

    model = DenseModel(width=args.width)
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3)
    gen = np.random.default_rng(0)
    images = torch.from_numpy(views.rgb).permute(0, 1, 4, 2, 3).float() / 255

    def batch():
        items = []
        for _ in range(args.batch_size):
            s = int(gen.integers(args.scenes))
            i, j = gen.choice(args.views, 2, replace=False)
            p = sample_pixel_pairs(
                views.depth[s, i],
                views.poses[s, i],
                views.depth[s, j],
                views.poses[s, j],
                views.K,
                gen,
            )
            items.append(
                (images[s, i], images[s, j], [torch.from_numpy(x) for x in vars(p).values()])
            )
        return items

    for label, train in (("forward only (baseline)", False), ("training step", True)):
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(args.steps):
            items = batch()
            a = torch.stack([x[0] for x in items])
            b = torch.stack([x[1] for x in items])
            with torch.set_grad_enabled(train):
                d = model(torch.cat([a, b]))
                loss = torch.stack(
                    [
                        pixelwise_contrastive_loss(d[i], d[len(a) + i], *x[2]).loss
                        for i, x in enumerate(items)
                    ]
                ).mean()
            if train:
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
        n = args.steps
        print(
            f"{label}: {(time.perf_counter() - wall) / n:.3f} s wall, "
            f"{(time.process_time() - cpu) / n:.3f} s CPU per step of {args.batch_size} pairs "
            f"(96 x 128 px, {sum(p.numel() for p in model.parameters()) / 1e6:.2f} M parameters)"
        )


if __name__ == "__main__":
    main()
