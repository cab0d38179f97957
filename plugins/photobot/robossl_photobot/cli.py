"""PhotoBot from the command line: train the offline DINO backbone on the project's renders.

``robossl photobot train-dino --out dino_tiny.pt --images 240 --steps 3000 --size 64``
renders ``--images`` studio photos (:func:`~robossl_photobot.gallery.generate_gallery`,
seeded), trains a ViT with the DINO objective on them
(:func:`~robossl_photobot.dino.train_dino`) and writes the teacher with
:func:`~robossl_photobot.vit.save_checkpoint`, atomically (a temporary file in the target's
folder, then a rename), so an interrupted run leaves no half-written checkpoint. The
result is what ``photobot.correspondences``' ``dino_weights=<path>`` reads. The core
dispatches ``robossl photobot ...`` here through the entry-point group ``robossl.commands``;
``python -m robossl_photobot.cli ...`` runs the same.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    """Run ``robossl photobot <command> ...``; returns the exit status (2: a bad argument)."""
    from robossl.errors import ConfigError

    args = _parser().parse_args(argv)
    try:
        return _train_dino(args)
    except ConfigError as err:
        print(f"robossl photobot {args.command}: {err}", file=sys.stderr)
        return 2


def _train_dino(args: argparse.Namespace) -> int:
    from robossl.errors import ConfigError

    for name in ("images", "steps", "size", "batch_size"):
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be at least 1")
    import numpy as np

    from robossl_photobot.dino import train_dino
    from robossl_photobot.gallery import generate_gallery
    from robossl_photobot.vit import save_checkpoint

    out = Path(args.out).expanduser()
    if out.is_dir():
        raise ConfigError(f"--out {out} is a folder; give a file path such as {out}/dino.pt")
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="robossl-dino-") as tmp:
        gallery = generate_gallery(
            Path(tmp) / "renders", num_images=args.images, image_size=args.size, seed=args.seed
        )
        images = np.stack([image.rgb() for image in gallery])
    rendered = time.perf_counter()
    seconds = rendered - start
    print(f"rendered {len(images)} images of {args.size} px in {seconds:.0f} s", flush=True)
    model, losses = train_dino(
        images, args.steps, variant=args.variant, batch_size=args.batch_size, seed=args.seed
    )
    trained = time.perf_counter()
    fd, tmp_path = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    os.close(fd)
    try:
        save_checkpoint(model, tmp_path)
        os.replace(tmp_path, out)
    except BaseException:
        Path(tmp_path).unlink(missing_ok=True)
        raise
    summary = {
        "checkpoint": str(out),
        "variant": args.variant,
        "images": len(images),
        "size": args.size,
        "steps": args.steps,
        "batch_size": args.batch_size,
        "seed": args.seed,
        "loss_first": round(losses[0], 4),
        "loss_last": round(losses[-1], 4),
        "render_s": round(rendered - start, 1),
        "train_s": round(trained - rendered, 1),
    }
    print(json.dumps(summary, indent=1))
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robossl photobot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train-dino", help="DINO-train a small ViT on studio renders")
    train.add_argument("--out", required=True, help="checkpoint file to write")
    train.add_argument("--images", type=int, default=240, help="studio renders to train on")
    train.add_argument("--steps", type=int, default=3000, help="optimiser steps")
    train.add_argument("--size", type=int, default=64, help="render height and width, px")
    train.add_argument("--seed", type=int, default=0, help="renders and training seed")
    train.add_argument("--batch-size", type=int, default=16)
    train.add_argument("--variant", default="tiny", help="ViT variant (robossl_photobot.vit)")
    return parser


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
