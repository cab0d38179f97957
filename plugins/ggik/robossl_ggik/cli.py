"""GGIK checkpoints from the command line: export a run's weights, evaluate a model.

``robossl ggik export RUN/checkpoints/last.ckpt panda.ckpt`` turns a Lightning checkpoint
into the small shipped form (weights and hyperparameters only, ``weights_only=True``).
``robossl ggik evaluate panda --goals 200`` prints Table 4.1's statistics of the shipped
model (or ``--checkpoint <path>``) on random reachable goals beside random configurations.
The core dispatches ``robossl ggik ...`` here through the entry-point group
``robossl.commands``; ``python -m robossl_ggik.cli ...`` runs the same.
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str]) -> int:
    """Run ``robossl ggik <command> ...``; returns the exit status (2: a bad argument)."""
    from robossl.errors import ConfigError

    args = _parser().parse_args(argv)
    try:
        return _run(args)
    except ConfigError as err:
        print(f"robossl ggik {args.command}: {err}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    if args.command == "export":
        from robossl_ggik.checkpoints import load_model, save_shipped

        print(save_shipped(load_model(args.source), args.target))
        return 0
    from robossl_ggik.summary import summarize

    stats = summarize(
        args.robot,
        args.checkpoint,
        args.goals,
        args.samples,
        args.keep,
        args.refine,
        args.seed,
        args.refine_iters,
    )
    print(json.dumps({k: round(v, 3) for k, v in stats.items()}, indent=1))
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robossl ggik", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    export = sub.add_parser("export", help="Lightning checkpoint -> shipped checkpoint")
    export.add_argument("source", help="a run's checkpoint, e.g. RUN/checkpoints/best.ckpt")
    export.add_argument("target", help="where to write the shipped checkpoint")
    ev = sub.add_parser("evaluate", help="errors on random reachable goals (Table 4.1)")
    ev.add_argument("robot", help="a robot name: panda, ur10, kuka, lwa4d, lwa4p")
    ev.add_argument("--checkpoint", default=None, help="default: the shipped model")
    ev.add_argument("--goals", type=int, default=200)
    ev.add_argument("--samples", type=int, default=32)
    ev.add_argument("--keep", type=int, default=32)
    ev.add_argument("--refine", action="store_true", help="polish with the local solver")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--refine-iters", type=int, default=100)
    return parser


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
