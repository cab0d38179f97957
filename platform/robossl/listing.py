"""``robossl plugins list|check``: the installed plugins and their configs, from metadata alone.

``list`` reads entry-point metadata and source files (nothing is imported) and fits the
table to the terminal; ``check`` (or ``list --check``) also imports and validates every
plugin. Both report entry points not named ``<plugin>.<name>``, config files that two
plugins ship (one would silently hide the other) and options not namespaced by their plugin.
Library distributions (robossl code with no entry points,
:func:`robossl.registry.list_libraries`) are rows of kind ``library``, one per import
package; ``check`` imports them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import re
import shutil
import sys
import textwrap

from robossl import configs, registry
from robossl.errors import ConfigError, PluginError

COLUMNS = ("kind", "name", "distribution", "version", "summary", "status")
LIBRARY = "library"
#: what ``--kind`` accepts: the plugin kinds and libraries
KINDS = (*sorted(registry.GROUPS), LIBRARY)
#: columns that shrink, most first, when the table is wider than the terminal
_SHRINKABLE = ("summary", "distribution", "name")
_MIN_WIDTH = {"summary": 20, "distribution": 12, "name": 12}
_CUT = "…"


def rows(kind: str | None = None, check: bool = False) -> list[dict[str, str]]:
    """One dict per plugin with the keys of ``--json``.

    Without ``check`` nothing is imported: status is ``found`` or ``broken`` from the
    source files. With ``check`` each plugin is imported and validated (status ``ok``).
    """
    if kind == LIBRARY:
        return library_rows(check)
    specs = registry.list_plugins(kind)
    counts: dict[tuple[str, str], int] = {}
    for spec in specs:
        counts[spec.kind, spec.name] = counts.get((spec.kind, spec.name), 0) + 1
    out = []
    for spec in specs:
        status, summary, error = registry.inspect_spec(spec)
        if check and status != "broken":
            try:
                registry.load_spec(spec)
                status = "ok"
            except PluginError as exc:
                status, error = "broken", str(exc)
        if counts[spec.kind, spec.name] > 1 and status != "broken":
            status = "duplicate"
            error = f"name also provided by another distribution; use {spec.qualified_name!r}"
        out.append(
            {
                "kind": spec.kind,
                "name": spec.name,
                "distribution": spec.distribution,
                "version": spec.version,
                "target": spec.target,
                "summary": plain_summary(summary),
                "status": status,
                "error": error,
            }
        )
    return out if kind is not None else out + library_rows(check)


def library_rows(check: bool = False) -> list[dict[str, str]]:
    """One row per import package of each library distribution (same keys as :func:`rows`).

    Without ``check`` the package is only located (``found``, or ``broken`` when it is not
    importable); with ``check`` it is imported (``ok``).
    """
    out = []
    for lib in registry.list_libraries():
        for package in lib.packages:
            status, error = _library_status(package, check)
            out.append(
                {
                    "kind": LIBRARY,
                    "name": package,
                    "distribution": lib.distribution,
                    "version": lib.version,
                    "target": package,
                    "summary": lib.summary,
                    "status": status,
                    "error": error,
                }
            )
    return out


def naming_problems(kind: str | None = None) -> list[str]:
    """One line per entry point not named ``<plugin>.<name>`` (metadata alone)."""
    if kind == LIBRARY:  # a library has no entry points to name
        return []
    problems = (registry.naming_problem(spec) for spec in registry.list_plugins(kind))
    return [line for line in problems if line]


def _library_status(package: str, check: bool) -> tuple[str, str]:
    if registry.locate_package(package) is None:
        return "broken", f"package {package!r} of this library is not importable"
    if not check:
        return "found", ""
    try:
        importlib.import_module(package)
    except Exception as exc:  # a library's import error is its row's error, nothing else's
        return "broken", f"importing {package} failed: {type(exc).__name__}: {exc}"
    return "ok", ""


def config_problems() -> list[str]:
    """One line per config path shipped twice, per evaluator file keyed other than its entry
    point, and per plugin with non-namespaced options."""
    lines = [
        f"config {path} is shipped by {' and '.join(providers)}: the first hides the others"
        for path, providers in configs.collisions().items()
    ]
    lines += configs.evaluator_key_problems()
    for provider, files in configs.namespace_problems().items():
        shown = ", ".join(files[:4]) + (f" and {len(files) - 4} more" if len(files) > 4 else "")
        lines.append(
            f"{provider}: options not namespaced by the plugin (<group>/<plugin>_<name>.yaml): "
            f"{shown}"
        )
    return lines


def claims_problems() -> list[str]:
    """One line per declared claim whose command does not compose (imports Hydra)."""
    from robossl.claims.checks import command_problems
    from robossl.claims.declared import installed_claims

    try:
        return command_problems(installed_claims())
    except ConfigError as exc:
        return [str(exc)]


def format_table(items: list[dict[str, str]], width: int | None = None) -> str:
    """The plugins as a table at most ``width`` columns wide (default: the terminal's).

    Cells that do not fit end in ``…``; the errors of broken plugins follow on indented,
    wrapped lines.
    """
    if not items:
        return "No robossl plugins installed. `robossl new-plugin NAME` scaffolds one."
    width = width or terminal_width()
    widths = _fit({c: max(len(c), *(len(i[c]) for i in items)) for c in COLUMNS}, width)
    lines = ["  ".join(c.upper().ljust(widths[c]) for c in COLUMNS).rstrip()]
    for item in items:
        lines.append("  ".join(_cell(item[c], widths[c]) for c in COLUMNS).rstrip())
        if item["error"]:
            lines += textwrap.wrap(
                item["error"], width, initial_indent="    ! ", subsequent_indent="      "
            )
    return "\n".join(lines)


#: width of the table when the output is not a terminal (a pipe, a file, a CI log)
PIPED_WIDTH = 100


def terminal_width() -> int:
    """The terminal's width; ``COLUMNS`` when set; :data:`PIPED_WIDTH` when piped."""
    if os.environ.get("COLUMNS", "").isdigit() or sys.stdout.isatty():
        return shutil.get_terminal_size().columns
    return PIPED_WIDTH


def plain_summary(text: str) -> str:
    """A docstring's first line without its markup: ````x````, ``:func:`x``` -> ``x``."""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", text)
    return re.sub(r"``([^`]+)``", r"\1", text)


def _fit(widths: dict[str, int], total: int) -> dict[str, int]:
    """Shrink the shrinkable columns, in order, until the table fits ``total`` columns."""
    widths = dict(widths)
    for column in _SHRINKABLE:
        excess = sum(widths.values()) + 2 * (len(widths) - 1) - total
        if excess <= 0:
            break
        widths[column] = max(_MIN_WIDTH[column], widths[column] - excess)
    return widths


def _cell(text: str, width: int) -> str:
    """``text`` padded to ``width``, or cut at a word boundary and marked with ``…``."""
    if len(text) <= width:
        return text.ljust(width)
    short = textwrap.shorten(text, width, placeholder=_CUT)
    if len(short) <= 1:  # a single long word: cut inside it
        short = text[: width - 1] + _CUT
    return short.ljust(width)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="robossl plugins", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    lister = sub.add_parser("list", help="list installed plugins (imports nothing)")
    lister.add_argument("--kind", choices=KINDS, help="only this kind")
    lister.add_argument("--json", action="store_true", help="print a JSON list of objects")
    lister.add_argument(
        "--check", action="store_true", help="import and validate every plugin (slower)"
    )
    sub.add_parser("check", help="import and validate every plugin and config; 1 on any fault")
    args = parser.parse_args(argv)
    check = args.command == "check" or args.check
    items = rows(getattr(args, "kind", None), check=check)
    problems = naming_problems(getattr(args, "kind", None)) + config_problems()
    if check:
        problems += claims_problems()
    if getattr(args, "json", False):
        print(json.dumps(items, indent=2))
        for line in problems:
            print(f"! {line}", file=sys.stderr)
    else:
        print(format_table(items))
        columns = terminal_width()
        for line in problems:
            print(textwrap.fill(line, columns, initial_indent="! ", subsequent_indent="  "))
    faults = any(i["status"] in ("broken", "duplicate") for i in items) or bool(problems)
    if check and not getattr(args, "json", False):
        print(_check_count(items, problems))
    return 1 if check and faults else 0


def _check_count(items: list[dict[str, str]], problems: list[str]) -> str:
    """The line ``plugins check`` ends with: what it checked and what it found."""
    bad = sum(i["status"] in ("broken", "duplicate") for i in items)
    kinds = sorted({i["kind"] for i in items})
    what = f"Checked {len(items)} plugins ({', '.join(kinds)}) and every config package"
    if not bad and not problems:
        return f"{what}: all import and validate."
    return f"{what}: {bad} broken or duplicate, {len(problems)} naming or config problems."
