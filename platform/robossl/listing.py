"""``robossl plugins list``: the installed plugins as a table or JSON, from metadata alone."""

from __future__ import annotations

import argparse
import json

from robossl import registry
from robossl.errors import PluginError

COLUMNS = ("kind", "name", "distribution", "version", "target", "summary", "status")


def rows(kind: str | None = None, check: bool = False) -> list[dict[str, str]]:
    """One dict per plugin with the keys of ``--json``.

    Without ``check`` nothing is imported: status is ``found`` or ``broken`` from the
    source files. With ``check`` each plugin is imported and validated (status ``ok``).
    """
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
                "summary": summary,
                "status": status,
                "error": error,
            }
        )
    return out


def format_table(items: list[dict[str, str]]) -> str:
    """A fixed-width table; errors of broken plugins follow on indented lines."""
    if not items:
        return "No robossl plugins installed. `robossl new-plugin NAME` scaffolds one."
    widths = {c: max(len(c), *(len(i[c]) for i in items)) for c in COLUMNS}
    widths["summary"] = min(widths["summary"], 60)
    line = "  ".join(c.upper().ljust(widths[c]) for c in COLUMNS)
    lines = [line.rstrip()]
    for item in items:
        cells = [item[c][: widths[c]].ljust(widths[c]) for c in COLUMNS]
        lines.append("  ".join(cells).rstrip())
        if item["error"]:
            lines.append(f"    ! {item['error']}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="robossl plugins", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    lister = sub.add_parser("list", help="list installed plugins")
    lister.add_argument("--kind", choices=sorted(registry.GROUPS), help="only this kind")
    lister.add_argument("--json", action="store_true", help="print a JSON list of objects")
    lister.add_argument(
        "--check", action="store_true", help="import and validate every plugin (slower)"
    )
    args = parser.parse_args(argv)
    items = rows(args.kind, check=args.check)
    print(json.dumps(items, indent=2) if args.json else format_table(items))
    return 1 if any(i["status"] == "broken" for i in items) and args.check else 0
