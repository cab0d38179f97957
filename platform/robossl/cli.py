"""The ``robossl`` command: subcommands, or a Hydra run when the first word is an override.

Subcommands import only what they need: ``robossl plugins list`` reads metadata
and never imports torch.
"""

from __future__ import annotations

import importlib
import os
import sys

from robossl.errors import RobosslError

#: subcommand -> module with ``main(argv) -> int``, imported only when that command runs.
SUBCOMMANDS: dict[str, str] = {
    "plugins": "robossl.listing",
    "report": "robossl.report",
    "new-plugin": "robossl.scaffold",
    "resume": "robossl.resume",
}

USAGE = """\
usage: robossl [OVERRIDE ...] [-m] [--cfg job] [--info searchpath] ...   run (Hydra)
       robossl plugins list [--kind KIND] [--json] [--check]             installed plugins
       robossl report DIR [DIR ...] [--format md|csv] [--metric M ...] [--sort M] [--desc]
                                                                         sweep/run tables
       robossl new-plugin NAME [--dir D]                                 scaffold a plugin
       robossl resume RUN_DIR [OVERRIDE ...]                             continue a killed run

Examples: robossl experiment=ggik/quick
          robossl -m experiment=ggik/quick seed=0,1,2 && robossl report outputs/multirun/<stamp>
"""


def main(argv: list[str] | None = None) -> int | None:
    """Entry point of the console script."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args in (["-h"], ["--help"]):
        print(USAGE)
        args = ["--help"]  # then Hydra's app help: the config groups and their options
    if args and args[0] in SUBCOMMANDS:
        try:
            return importlib.import_module(SUBCOMMANDS[args[0]]).main(args[1:])
        except RobosslError as exc:
            print(f"robossl {args[0]}: error: {exc}", file=sys.stderr)
            return 2
    if args and not args[0].startswith("-") and "=" not in args[0]:
        known = ", ".join(SUBCOMMANDS)
        raise SystemExit(
            f"robossl: unknown command {args[0]!r}. Commands: {known}; anything else is a Hydra "
            f"override such as `experiment=ggik/quick`.\n\n{USAGE}"
        )
    # Rendering backend chosen once, before any simulator module imports mujoco.
    os.environ.setdefault("MUJOCO_GL", "egl")
    from robossl.app import hydra_main

    sys.argv = [sys.argv[0] or "robossl", *args]
    return hydra_main()


def console() -> None:
    """Console-script wrapper that turns the return value into the exit status."""
    code = main()
    raise SystemExit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    console()
