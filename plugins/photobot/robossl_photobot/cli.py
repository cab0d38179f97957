"""PhotoBot from the command line: train the offline DINO backbone on the project's renders.

``robossl photobot train-dino --out dino_tiny.pt --images 600 --size 96 --width 128``
renders ``--images`` studio photos (:func:`~robossl_photobot.gallery.generate_gallery`,
seeded), trains a ViT with the DINO objective on them
(:func:`~robossl_photobot.dino.train_dino`) and writes the teacher with
:func:`~robossl_photobot.vit.save_checkpoint`, atomically and with its checksum file, so an
interrupted run leaves no half-written checkpoint. The
result is what ``photobot.correspondences``' ``dino_weights=<path>`` reads. The core
dispatches ``robossl photobot ...`` here through the entry-point group ``robossl.commands``;
``python -m robossl_photobot.cli ...`` runs the same.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


def main(argv: list[str]) -> int:
    """Run ``robossl photobot <command> ...``; returns the exit status (2: a bad argument)."""
    from robossl.errors import ConfigError

    args = _parser().parse_args(argv)
    args.argv = list(argv)
    try:
        return _train_dino(args)
    except ConfigError as err:
        print(f"robossl photobot {args.command}: {err}", file=sys.stderr)
        return 2


def _train_dino(args: argparse.Namespace) -> int:
    from robossl.errors import ConfigError

    for name in ("images", "steps", "size", "batch_size", "global_size", "local_size"):
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be at least 1")
    if args.width is not None and args.width < 1:
        raise ConfigError("--width must be at least 1")
    if not args.lr > 0:
        raise ConfigError("--lr must be positive")
    if not 0 < args.teacher_temp < 1:
        raise ConfigError(f"--teacher-temp {args.teacher_temp}: need a temperature in (0, 1)")
    if not 0 <= args.hue <= 1:
        raise ConfigError(f"--hue {args.hue}: need a share of +-180 degrees in [0, 1]")
    for name in ("global_scale", "local_scale"):
        low, high = getattr(args, name)
        if not 0 < low <= high <= 1:
            raise ConfigError(f"--{name.replace('_', '-')} {low} {high}: need 0 < MIN <= MAX <= 1")

    import numpy as np

    from robossl_photobot.dino import train_dino
    from robossl_photobot.vit import save_checkpoint

    out = Path(args.out).expanduser()
    if out.is_dir():
        raise ConfigError(f"--out {out} is a folder; give a file path such as {out}/dino.pt")
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    images = _renders(args)
    rendered, cpu = time.perf_counter(), time.process_time()
    print(f"{len(images)} renders of {images.shape[1]} x {images.shape[2]} px", flush=True)
    model, history = train_dino(
        images,
        args.steps,
        variant=args.variant,
        batch_size=args.batch_size,
        seed=args.seed,
        lr=args.lr,
        global_size=args.global_size,
        local_size=args.local_size,
        global_scale=tuple(args.global_scale),
        local_scale=tuple(args.local_scale),
        hue=args.hue,
        teacher_temp=args.teacher_temp,
        log_every=max(1, args.steps // 10),
    )
    trained, cpu = time.perf_counter(), time.process_time() - cpu
    tail = slice(-max(1, args.steps // 10), None)
    summary = {
        "checkpoint": str(out),
        "command": "robossl photobot " + " ".join(args.argv),
        "variant": args.variant,
        "images": len(images),
        "size": [int(images.shape[1]), int(images.shape[2])],
        "steps": args.steps,
        "batch_size": args.batch_size,
        "seed": args.seed,
        "loss_first": round(history["loss"][0], 4),
        "loss_last": round(float(np.mean(history["loss"][tail])), 4),
        "teacher_entropy_last": round(float(np.mean(history["entropy"][tail])), 3),
        "teacher_usage_last": round(float(np.mean(history["usage"][tail])), 1),
        "render_s": round(rendered - start, 1),
        "train_s": round(trained - rendered, 1),
        "train_cpu_s": round(cpu, 1),
    }
    save_checkpoint(model, out, training=summary)
    print(json.dumps(summary, indent=1))
    return 0


def _renders(args: argparse.Namespace) -> np.ndarray:
    """The training renders, ``(N, H, W, 3)`` uint8: rendered into a temporary folder, or
    into ``--renders`` and reused from there when it already holds them, so several training
    runs share one rendering."""
    import numpy as np

    from robossl.errors import ConfigError
    from robossl_photobot.gallery import Gallery, generate_gallery

    width = args.width or args.size
    if args.renders is None:
        with tempfile.TemporaryDirectory(prefix="robossl-dino-") as tmp:
            gallery = generate_gallery(
                Path(tmp) / "renders", args.images, args.size, args.seed, width=width
            )
            return np.stack([image.rgb() for image in gallery])
    folder = Path(args.renders).expanduser()
    if not folder.is_dir() or not any(folder.iterdir()):
        generate_gallery(folder, args.images, args.size, args.seed, width=width)
    images = np.stack([image.rgb() for image in Gallery(folder)])
    if images.shape[:3] != (args.images, args.size, width):
        raise ConfigError(
            f"--renders {folder} holds {images.shape[0]} renders of {images.shape[1]} x "
            f"{images.shape[2]} px, not {args.images} of {args.size} x {width}; "
            "point it at an empty folder or match --images/--size/--width"
        )
    return images


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robossl photobot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train-dino", help="DINO-train a small ViT on studio renders")
    train.add_argument("--out", required=True, help="checkpoint file to write")
    train.add_argument("--images", type=int, default=240, help="studio renders to train on")
    train.add_argument("--steps", type=int, default=3000, help="optimiser steps")
    train.add_argument("--size", type=int, default=64, help="render height (and width), px")
    train.add_argument("--width", type=int, default=None, help="render width, px (default: --size)")
    train.add_argument("--seed", type=int, default=0, help="renders and training seed")
    train.add_argument("--batch-size", type=int, default=16)
    train.add_argument("--lr", type=float, default=1e-4, help="peak learning rate (AdamW)")
    train.add_argument("--global-size", type=int, default=64, help="global crop side, px")
    train.add_argument("--local-size", type=int, default=32, help="local crop side, px")
    train.add_argument(
        "--global-scale",
        type=float,
        nargs=2,
        default=(0.4, 1.0),
        metavar=("MIN", "MAX"),
        help="area share of the image a global crop covers",
    )
    train.add_argument(
        "--local-scale",
        type=float,
        nargs=2,
        default=(0.05, 0.4),
        metavar=("MIN", "MAX"),
        help="area share of the image a local crop covers",
    )
    train.add_argument(
        "--hue", type=float, default=0.0, help="hue jitter, share of +-180 degrees (0: none)"
    )
    train.add_argument(
        "--teacher-temp", type=float, default=0.04, help="teacher softmax temperature"
    )
    train.add_argument("--variant", default="tiny", help="ViT variant (robossl_photobot.vit)")
    train.add_argument(
        "--renders",
        default=None,
        help="folder to keep the renders in and reuse them from (as made: --seed then "
        "seeds the training only)",
    )
    return parser


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
