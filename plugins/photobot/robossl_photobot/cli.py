"""PhotoBot from the command line: the section 6.3 workflow, and exporting dense weights.

``robossl photobot workflow --scene confident_human --query "a photo of me looking
confident" --out DIR`` runs steps 1-7 of section 6.3.1 in the studio
(:func:`~robossl_photobot.workflow.run_workflow`) and writes ``workflow.png`` and
``workflow.json``. ``robossl photobot export-dense RUN/checkpoints/last.ckpt dense.ckpt``
writes a ``photobot.dense`` run's network alone, with its ``.sha256`` (the shipped form).
The core dispatches ``robossl photobot ...`` here through the entry-point group
``robossl.commands``; ``python -m robossl_photobot.cli ...`` runs the same.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

_SCENES = (
    "mug_and_book",
    "mug_and_book_distractors",
    "plate_and_utensils",
    "plate_and_utensils_distractors",
    "human_and_cellphone",
    "confident_human",
)


def main(argv: list[str]) -> int:
    """Run ``robossl photobot <command> ...``; returns the exit status (2: a bad argument)."""
    from robossl.errors import ConfigError

    args = _parser().parse_args(argv)
    try:
        return _run(args)
    except ConfigError as err:
        print(f"robossl photobot {args.command}: {err}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    if args.command == "export-dense":
        from robossl_photobot.dense.matcher import export_dense

        print(export_dense(args.source, args.target))
        return 0
    import torch

    from robossl_photobot.evaluators.pairs import feature_matcher
    from robossl_photobot.gallery import Gallery
    from robossl_photobot.studio import make_studio
    from robossl_photobot.workflow import run_workflow

    torch.set_num_threads(1)
    matcher = feature_matcher(  # first: a wrong weights path costs no rendering
        args.matcher, args.dino_weights, args.image_size, args.seed, args.dense_weights
    )
    gallery = Gallery(_gallery_folder(args))
    env = make_studio(args.image_size, args.seed, scene=args.scene, width=args.width)
    env.reset()
    result = run_workflow(
        args.query,
        env,
        gallery,
        matcher,
        args.matcher,
        args.out,
        k=args.k,
        steps=args.steps,
        seed=args.seed,
    )
    print(json.dumps(result.to_json()["view_match"], indent=1))
    print(f"wrote {Path(args.out) / 'workflow.png'} and {Path(args.out) / 'workflow.json'}")
    return 0


def _gallery_folder(args: argparse.Namespace) -> Path:
    """``--gallery``, or a generated gallery of ``--gallery-images`` in the dataset cache."""
    if args.gallery:
        return Path(args.gallery)
    from robossl.cache import get_or_build
    from robossl_photobot.gallery import generate_gallery

    size, count, seed = args.image_size, args.gallery_images, args.gallery_seed
    config = {"num_images": count, "image_size": size, "seed": seed}

    def build(folder: Path) -> None:
        generate_gallery(folder, count, size, seed=seed)

    return get_or_build(args.cache_dir, "photobot-gallery", config, "1", build)


def _parser() -> argparse.ArgumentParser:
    import os

    parser = argparse.ArgumentParser(prog="robossl photobot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    flow = sub.add_parser("workflow", help="query -> suggestion -> pose -> adjustment -> photo")
    flow.add_argument("--query", required=True, help='e.g. "a photo of me looking confident"')
    flow.add_argument(
        "--scene",
        choices=_SCENES,
        default="confident_human",
        help="the studio preset the robot photographs",
    )
    flow.add_argument("--seed", type=int, default=0, help="the scene's seed (and the loop's)")
    flow.add_argument("--out", required=True, help="folder for workflow.png and workflow.json")
    flow.add_argument(
        "--matcher", choices=("dense", "dense_privileged", "dino", "sift"), default="dense"
    )
    flow.add_argument(
        "--dense-weights",
        default="shipped",
        help="shipped, or a photobot.dense run's checkpoints/last.ckpt",
    )
    flow.add_argument(
        "--dino-weights",
        default="random",
        help="random, a photobot.dino checkpoint, or the official ViT-S/8 file",
    )
    flow.add_argument("--gallery", default=None, help="a gallery folder (default: generated)")
    flow.add_argument("--gallery-images", type=int, default=75, help="generated gallery size")
    flow.add_argument("--gallery-seed", type=int, default=0)
    flow.add_argument("--cache-dir", default=os.environ.get("ROBOSSL_CACHE", "data/cache"))
    flow.add_argument("--image-size", type=int, default=96, help="render height, px")
    flow.add_argument("--width", type=int, default=128, help="the robot camera's width, px")
    flow.add_argument("--k", type=int, default=30, help="correspondences per step")
    flow.add_argument("--steps", type=int, default=8, help="camera moves at most")
    export = sub.add_parser("export-dense", help="photobot.dense run checkpoint -> shipped file")
    export.add_argument("source", help="a run's checkpoints/last.ckpt")
    export.add_argument("target", help="where to write it (its .sha256 beside it)")
    return parser


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
