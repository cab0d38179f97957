"""The ``robossl`` command: subcommands, or a Hydra run when the first word is an override.

Subcommands import only what they need: ``robossl plugins list`` reads metadata and never
imports torch. Plugins add subcommands through the entry-point group ``robossl.commands``
(a module with ``main(argv) -> int``); ``robossl --help`` lists them.
"""

from __future__ import annotations

import importlib
import os
import sys

from robossl.errors import PluginError, RobosslError

#: the core's subcommands -> module with ``main(argv) -> int``, imported only when run.
SUBCOMMANDS: dict[str, str] = {
    "plugins": "robossl.listing",
    "report": "robossl.report",
    "new-plugin": "robossl.scaffold",
    "resume": "robossl.resume",
    "claims": "robossl.claims.cli",
}

USAGE = """\
usage: robossl [OVERRIDE ...] [-m] [--cfg job] [--info searchpath] ...   run (Hydra)
       robossl plugins list [--kind KIND] [--json] [--check]             installed plugins
       robossl plugins check                                             import and validate all
       robossl report DIR [DIR ...] [--format md|csv] [--metric M ...] [--sort M] [--desc]
                                                                         sweep/run tables
       robossl new-plugin NAME [--dir D]                                 scaffold a plugin
       robossl resume RUN_DIR [OVERRIDE ...]                             continue a stopped run
       robossl claims [--plugin P] [--markdown | --check | --write]      claims and verdicts
       robossl claims record RUN_DIR [--claim ID]                        record a measurement

Examples: robossl experiment=ggik/quick
          robossl -m experiment=ggik/quick seed=0,1,2 && robossl report outputs/multirun/<stamp>
"""


def main(argv: list[str] | None = None) -> int | None:
    """Entry point of the console script."""
    args = list(sys.argv[1:] if argv is None else argv)
    # Rendering backend chosen once, before any simulator module imports mujoco.
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args in (["-h"], ["--help"]):
        print(USAGE + _plugin_commands_help())
        args = ["--help"]  # then Hydra's app help: the config groups and their options
    elif args and not args[0].startswith("-") and "=" not in args[0]:
        return _subcommand(args[0], args[1:])
    try:
        from robossl.preflight import check_command_line

        check_command_line(args)
    except RobosslError as exc:
        print(f"robossl: error: {exc}", file=sys.stderr)
        return 2
    sys.argv = [sys.argv[0] or "robossl", *args]
    return _run_hydra(args)


def _run_hydra(args: list[str]) -> int | None:
    """The Hydra application, with Hydra's own errors answered in the project's words.

    Hydra prints its exceptions itself unless ``HYDRA_FULL_ERROR=1``; the CLI sets it for
    the call so the exception reaches it here: a key that cannot be overridden gets the
    paragraph of :mod:`robossl.composition` instead of Hydra's advice to append the typo.
    A user who set ``HYDRA_FULL_ERROR=1`` gets Hydra's traceback, as Hydra would give it.
    """
    from hydra.errors import CompactHydraException, ConfigCompositionException

    from robossl.app import hydra_main

    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        return hydra_main()
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        return hydra_main()
    except ConfigCompositionException as exc:
        from robossl.composition import explain_composition

        message = explain_composition(str(exc), args)
        cause = f" ({exc.__cause__})" if exc.__cause__ is not None else ""
        print(f"robossl: error: {message or f'{exc}{cause}'}", file=sys.stderr)
        return 2
    except CompactHydraException as exc:
        print(str(exc), file=sys.stderr)
        return 1
    finally:
        os.environ.pop("HYDRA_FULL_ERROR", None)


def _subcommand(name: str, argv: list[str]) -> int:
    """Run a core or plugin subcommand; a user error is one line on stderr, status 2."""
    try:
        module = _command_module(name)
        code = module.main(argv)
    except RobosslError as exc:
        print(f"robossl {name}: error: {exc}", file=sys.stderr)
        return 2
    return code if isinstance(code, int) else 0


def _command_module(name: str):
    if name in SUBCOMMANDS:
        return importlib.import_module(SUBCOMMANDS[name])
    from robossl import registry

    try:
        return registry.load("command", name)
    except PluginError as exc:
        if name not in {s.name for s in registry.list_plugins("command")}:
            commands = ", ".join(
                [*SUBCOMMANDS, *(s.name for s in registry.list_plugins("command"))]
            )
            raise SystemExit(
                f"robossl: unknown command {name!r}. Commands: {commands}; anything else is a "
                f"Hydra override such as `experiment=ggik/quick`.\n\n{USAGE}"
            ) from None
        raise exc


def _plugin_commands_help() -> str:
    """Lines for ``--help`` naming each plugin command and its one-line summary."""
    from robossl import registry

    specs = registry.list_plugins("command")
    if not specs:
        return ""
    width = max(len(s.name) for s in specs)
    lines = ["", "Plugin commands (robossl NAME --help for each):"]
    for spec in specs:
        summary = registry.inspect_spec(spec)[1]
        lines.append(f"  {spec.name.ljust(width)}  {summary}  [{spec.distribution}]".rstrip())
    return "\n".join(lines) + "\n"


def console() -> None:
    """Console-script wrapper that turns the return value into the exit status."""
    code = main()
    raise SystemExit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    console()
