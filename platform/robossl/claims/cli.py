"""``robossl claims``: the dissertation's claims, our measurements and the verdicts.

robossl claims [--plugin P] [--markdown]     the table (all installed plugins)
robossl claims --check                       1 when a doc's generated block is stale
robossl claims --write                       rewrite the docs' generated blocks
robossl claims record RUN_DIR [--claim ID]   extract a run's (or sweep's) measurement
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robossl.claims.declared import installed_claims
from robossl.claims.records import finished_runs, record_runs
from robossl.claims.table import markdown_table, rows, stale_blocks, text_report, write_blocks
from robossl.errors import ConfigError

__all__ = ["main"]


def main(argv: list[str]) -> int:
    """Run ``robossl claims``; 1 for ``--check`` with stale docs, else 0."""
    if argv[:1] == ["record"]:
        return _record(argv[1:])
    parser = argparse.ArgumentParser(prog="robossl claims", description=__doc__.split("\n")[0])
    parser.add_argument("--plugin", action="append", help="only this plugin (repeatable)")
    parser.add_argument("--markdown", action="store_true", help="Markdown tables per plugin")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="fail when a doc's block is stale")
    mode.add_argument("--write", action="store_true", help="rewrite the docs' claims blocks")
    parser.add_argument(
        "--root",
        type=Path,
        default=Path("."),
        help="the checkout whose README.md and plugins/<name>/docs/results.md hold the blocks",
    )
    args = parser.parse_args(argv)
    plugins = _selected(args.plugin)
    table = rows(plugins)
    if args.write:
        for path in write_blocks(rows(installed_claims()), args.root):
            print(f"wrote {path}")
        return 0
    if args.check:
        problems = stale_blocks(rows(installed_claims()), args.root)
        for line in problems:
            print(f"! {line}")
        if problems:
            print("Run `robossl claims --write` (markers missing: paste the two marker lines).")
        return 1 if problems else 0
    if args.markdown:
        for plugin in plugins:
            print(f"## {plugin.plugin}\n")
            print(markdown_table([r for r in table if r.plugin is plugin]) + "\n")
        return 0
    from robossl.listing import terminal_width

    print(text_report(table, terminal_width()))
    return 0


def _record(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="robossl claims record",
        description="Extract the metrics declared claims read from finished runs.",
    )
    parser.add_argument("runs", nargs="+", help="run dirs or multirun dirs")
    parser.add_argument("--claim", action="append", help="only this claim, <plugin>.<id>")
    args = parser.parse_args(argv)
    runs = [run for path in args.runs for run in finished_runs(_path(path))]
    only = set(args.claim) if args.claim else None
    plugins = installed_claims()
    for plugin, claim, path in record_runs(runs, plugins, only):
        outcome = claim.rule.decide([run.metrics() for run in runs])
        print(f"{plugin.qualified(claim)}: {outcome.verdict} ({outcome.ours}) -> {path}")
    return 0


def _selected(names: list[str] | None):
    plugins = installed_claims()
    if not names:
        return plugins
    known = {p.plugin: p for p in plugins}
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ConfigError(
            f"No claims from plugin(s) {', '.join(unknown)}. Plugins with claims: "
            f"{', '.join(known) or 'none installed'}."
        )
    return tuple(known[n] for n in names)


def _path(text: str) -> Path:
    path = Path(text)
    if not path.exists():
        raise ConfigError(f"{text} does not exist; pass a run dir or a multirun dir")
    return path


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
