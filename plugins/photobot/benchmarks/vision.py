"""PhotoBot vision timings (one thread): descriptors, correspondences, PnP, with a baseline.

Prints, beside a 1-thread fp32 matmul of the ViT's shape measured in the same run (the
peak the ViT can hope for): descriptor extraction ms per 224 px image (tiny ViT and
ViT-S/8, random weights, stride 4: a 55 x 55 grid) with its fraction of that peak,
DINO and SIFT correspondence ms per pair, and PnP ms per solve for each estimator.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python plugins/photobot/benchmarks/vision.py
"""

from __future__ import annotations

import numpy as np
import torch

from robossl.benchmarking import best_time
from robossl_photobot.matchers import DinoMatcher, SiftMatcher
from robossl_photobot.pnp import solve_view
from robossl_photobot.vit import build_vit


def vit_flop(config, tokens: int) -> float:
    """Multiply-adds x 2 of one forward pass over ``tokens`` (matmuls only)."""
    d, t = config.embed_dim, tokens
    per_block = 2 * t * d * (3 * d + d + 2 * int(config.mlp_ratio * d)) + 4 * t * t * d
    return config.depth * per_block


def image(seed: int) -> np.ndarray:
    """A textured 224 px test image (smoothed noise: patches differ, as in a photo)."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 255, (28, 28, 3)).astype(np.uint8)
    import cv2

    return cv2.resize(coarse, (224, 224), interpolation=cv2.INTER_CUBIC)


def main() -> None:
    torch.set_num_threads(1)
    tokens = 55 * 55 + 1
    a, b = torch.randn(tokens, 384), torch.randn(384, 1536)
    seconds = best_time(lambda: a @ b, repeats=10, warmup=2)
    peak = 2 * tokens * 384 * 1536 / seconds / 1e9
    print(f"baseline: 1-thread matmul ({tokens} x 384) @ (384 x 1536): {peak:.0f} GFLOP/s")
    first, second = image(0), image(1)
    for variant in ("tiny", "vit_s8"):
        torch.manual_seed(0)
        matcher = DinoMatcher(build_vit(variant), stride=4, load_size=224)
        seconds = best_time(lambda m=matcher: m.dense(first), repeats=3, warmup=1)
        flop = vit_flop(matcher.model.config, tokens)
        print(
            f"descriptors {variant:6s} 224 px stride 4: {seconds * 1e3:8.1f} ms/image, "
            f"{flop / 1e9:6.1f} GFLOP, {flop / seconds / 1e9 / peak:5.1%} of the matmul peak"
        )
        seconds = best_time(lambda m=matcher: m.match(first, second, 30), repeats=2, warmup=1)
        print(f"correspondences {variant:6s} k=30: {seconds * 1e3:8.1f} ms/pair")
    sift = SiftMatcher()
    seconds = best_time(lambda: sift.match(first, second, 30), repeats=5, warmup=1)
    print(f"correspondences SIFT + ratio:  {seconds * 1e3:8.1f} ms/pair")

    rng = np.random.default_rng(0)
    K = np.array([[200.0, 0, 111.5], [0, 200.0, 111.5], [0, 0, 1]])
    n = 50
    pixels = np.stack([rng.integers(0, 224, n), rng.integers(0, 224, n)], 1).astype(float)
    depth = np.zeros((224, 224), np.float32)
    depth[pixels[:, 1].astype(int), pixels[:, 0].astype(int)] = rng.uniform(0.8, 1.5, n)
    reference = pixels + rng.normal(0, 2, (n, 2)) + [6.0, -4.0]
    wrong = rng.choice(n, 15, replace=False)
    reference[wrong] = rng.uniform(0, 224, (15, 2))
    for estimator in [
        "none",
        ("ransac", 5),
        ("ransac", 10),
        ("ransac", 50),
        ("ransac", 200),
        ("magsac", 50),
    ]:
        seconds = best_time(
            lambda e=estimator: solve_view(reference, pixels, depth, K, np.eye(4), e),
            repeats=20,
            warmup=2,
        )
        print(f"PnP {str(estimator):16s} {n} points, 30 % outliers: {seconds * 1e3:7.2f} ms/solve")


if __name__ == "__main__":
    main()
