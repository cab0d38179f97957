"""``robossl report``: runs and sweeps as one table, ``mean ± std`` over seeds.

Each run dir holds ``metrics.json`` (flat floats) and ``.hydra/overrides.yaml`` (the
run's command-line overrides, as Hydra writes them). Runs whose overrides agree once
``seed`` is removed form one row, so a sweep over ``seed=0,1,2`` reads like the
dissertation's tables: one line per setting, the spread over seeds beside the mean.
Reading only; nothing is written into the run dirs. Imports neither torch nor plugins;
run dirs are read through :class:`robossl.rundir.RunDir`, overrides parsed by Hydra.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import fnmatch
import io
import math
import os
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from robossl.errors import ConfigError
from robossl.rundir import RunDir

__all__ = [
    "Row",
    "Stat",
    "Table",
    "build_table",
    "find_runs",
    "format_csv",
    "format_markdown",
    "format_stat",
    "main",
    "select_metrics",
]

METRICS = "metrics.json"
NO_METRICS = "no metrics.json (failed or unfinished)"
_IGNORED = {("ckpt", "last")}  # a resumed run is the same run as before it was killed


@dataclass(frozen=True)
class Stat:
    """One metric over the runs of a row.

    Attributes:
        mean: the mean (NaN when any run reported NaN).
        std: the sample standard deviation (ddof=1), None when only one run has the metric.
        n: how many runs of the row report this metric.
    """

    mean: float
    std: float | None
    n: int


@dataclass(frozen=True)
class Row:
    """The runs that share one override set (``seed`` aside).

    Attributes:
        overrides: every override of these runs except ``seed``, as ``key -> value``.
        runs: the run dirs of this row, sorted.
        stats: ``metric -> Stat`` for each metric at least one of the runs reports.
    """

    overrides: dict[str, str]
    runs: tuple[Path, ...]
    stats: dict[str, Stat]

    @property
    def n(self) -> int:
        """Number of runs (usually seeds) in this row."""
        return len(self.runs)


@dataclass(frozen=True)
class Table:
    """What ``robossl report`` prints.

    Attributes:
        rows: the rows, sorted.
        columns: override keys whose values differ between rows (the table's first columns).
        constant: overrides shared by every row, printed once above the table.
        metrics: the metric columns: sorted by name, or in the order ``--metric`` chose.
        skipped: run dirs left out, with the reason (e.g. no ``metrics.json``).
    """

    rows: list[Row]
    columns: list[str]
    constant: dict[str, str]
    metrics: list[str]
    skipped: dict[Path, str] = field(default_factory=dict)


def build_table(
    run_dirs: Iterable[str | os.PathLike[str]],
    metrics: Sequence[str] | None = None,
    *,
    sort: str | None = None,
    descending: bool = False,
) -> Table:
    """Group runs by their overrides (minus ``seed``) and summarise each metric.

    Args:
        run_dirs: run dirs, sweep dirs (searched recursively for run dirs), or a mix.
        metrics: metric names, ``/``-prefixes (``eval/ggik.accuracy``) or glob patterns
            (``eval/*/success``); None selects every metric.
        sort: a metric (rows by its mean) or an override key (rows by its value);
            default the first selected metric. Ties go by the override values.
        descending: sort from largest to smallest.

    Returns:
        The table; runs that have no readable ``metrics.json`` are in ``skipped``.

    Raises:
        ConfigError: a path is not a folder, holds no runs, or ``metrics``/``sort``
            names nothing that the runs report.
    """
    runs, skipped = {}, {}
    for run in find_runs(run_dirs):
        try:
            runs[run] = _read_run(run)
        except _Unreadable as err:
            skipped[run] = str(err)
    groups: dict[tuple[tuple[str, str], ...], list[Path]] = {}
    for run, (overrides, _) in runs.items():
        groups.setdefault(tuple(sorted(overrides.items())), []).append(run)
    available = sorted({m for _, values in runs.values() for m in values})
    rows = [_row(dict(key), paths, {p: runs[p] for p in paths}) for key, paths in groups.items()]
    columns, constant = _split_overrides(runs.values())
    selected = select_metrics(available, metrics) if metrics else _headline(runs, available)
    by = sort or (selected[0] if selected else None)
    rows = _sorted(rows, columns, available, by, descending)
    return Table(rows, columns, constant, selected, skipped)


def _headline(runs: dict[Path, _Run], available: list[str]) -> list[str]:
    """The columns of a table without ``--metric``: the runs' headline metrics (what each
    evaluator names first, ``headline.json``) and the final ``val/loss``; every metric when
    no run names any (runs written before headlines were recorded)."""
    names: list[str] = []
    for run in runs:
        names += RunDir(run).headline()
    chosen = list(dict.fromkeys(n for n in names if n in available))
    if not chosen:
        return available
    return [*(["val/loss"] if "val/loss" in available else []), *chosen]


def find_runs(paths: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """Every run dir in or under ``paths``: a folder with metrics.json or .hydra/.

    Raises:
        ConfigError: a path does not exist, is not a folder, or holds no run dir.
    """
    found: dict[Path, Path] = {}  # resolved -> as given, so a run passed twice counts once
    for path in map(Path, paths):
        if not path.is_dir():
            raise ConfigError(
                f"DIR {str(path)!r} does not exist or is not a folder; pass run or sweep dirs"
            )
        runs = _walk(path)
        if not runs:
            raise ConfigError(
                f"no run dirs under {str(path)!r} (a run dir holds {METRICS} or .hydra/)"
            )
        for run in runs:
            found.setdefault(run.resolve(), run)
    return list(found.values())


def select_metrics(available: Sequence[str], patterns: Sequence[str]) -> list[str]:
    """The metrics matching ``patterns``, in pattern order (each metric once).

    Raises:
        ConfigError: a pattern matches no metric; the message lists close names.
    """
    chosen: dict[str, None] = {}
    for pattern in patterns:
        hits = [m for m in available if _matches(m, pattern)]
        if not hits:
            close = difflib.get_close_matches(pattern, available, n=3)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise ConfigError(
                f"--metric {pattern!r} matches no metric; {hint}"
                f"the runs report: {', '.join(available) or '(none)'}"
            )
        chosen.update((m, None) for m in hits)
    return list(chosen)


def format_markdown(table: Table) -> str:
    """The table as aligned GitHub Markdown, with the constant overrides and notes above."""
    head = [m.replace("|", "\\|") for m in [*table.columns, "n", *table.metrics]]
    body = [
        [*_override_cells(row, table.columns), str(row.n), *_stat_cells(row, table.metrics)]
        for row in table.rows
    ]
    widths = [max(3, *(len(c) for c in col)) for col in zip(head, *body, strict=True)]
    aligns = ["---"] * len(table.columns) + ["--:"] * (1 + len(table.metrics))
    rule = [
        "-" * (w - 1) + ":" if a == "--:" else "-" * w for a, w in zip(aligns, widths, strict=True)
    ]
    lines = [_md_line(cells, widths, aligns) for cells in (head, rule, *body)]
    return "\n".join([*_notes(table), "", *lines]) + "\n"


def format_csv(table: Table) -> str:
    """The table as CSV: override columns, ``n``, then mean, std and n of each metric."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    stat_head = [f"{m}{suffix}" for m in table.metrics for suffix in (" mean", " std", " n")]
    writer.writerow([*table.columns, "n", *stat_head])
    for row in table.rows:
        stats = [row.stats.get(m) for m in table.metrics]
        values = [v for s in stats for v in _csv_stat(s)]
        writer.writerow([*(row.overrides.get(c, "") for c in table.columns), row.n, *values])
    return out.getvalue()


def format_stat(stat: Stat) -> str:
    """``mean ± std`` with two significant digits of the std and the mean to match."""
    if stat.std is None:
        return _number_text(stat.mean)
    if not (math.isfinite(stat.mean) and math.isfinite(stat.std)) or stat.std == 0:
        return f"{_number_text(stat.mean)} ± {_number_text(stat.std)}"
    decimals = max(0, 1 - math.floor(math.log10(stat.std)))
    if decimals > 8 or abs(stat.mean) >= 1e7:
        return f"{stat.mean:.3e} ± {stat.std:.1e}"
    return f"{stat.mean:.{decimals}f} ± {stat.std:.{decimals}f}"


def main(argv: Sequence[str] | None = None) -> int:
    """``robossl report DIR [DIR ...] [--format md|csv] [--metric M ...] [--sort M]``."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as done:  # --help or a usage error, already printed by argparse
        return done.code if isinstance(done.code, int) else 2
    patterns = [p for item in args.metric or [] for p in item.split(",") if p]
    try:
        table = build_table(args.dirs, patterns or None, sort=args.sort, descending=args.desc)
    except ConfigError as err:
        print(f"robossl report: error: {err}", file=sys.stderr)
        return 2
    if not table.rows:
        print("\n".join(_notes(table)), file=sys.stderr)
        print("robossl report: error: no run has a metrics.json to report", file=sys.stderr)
        return 1
    if args.format == "csv":
        print("\n".join(_notes(table)), file=sys.stderr)
        sys.stdout.write(format_csv(table))
    else:
        sys.stdout.write(format_markdown(table))
    return 0


# --- reading runs -----------------------------------------------------------------------------


_Run = tuple[dict[str, str], dict[str, float]]  # (overrides without seed, metrics)


class _Unreadable(Exception):
    """A run dir that cannot be part of the table; the message says why."""


def _walk(path: Path) -> list[Path]:
    """Run dirs at or below ``path``; the search does not go inside a run dir."""
    if _is_run(path):
        return [path]
    runs = []
    for sub in sorted((p for p in path.iterdir() if p.is_dir()), key=_natural):
        if not sub.name.startswith(".") and not sub.is_symlink():
            runs += _walk(sub)
    return runs


def _is_run(path: Path) -> bool:
    return RunDir(path).is_run()


def _read_run(run: Path) -> _Run:
    """``(overrides without seed, metrics)`` of one run dir."""
    rundir = RunDir(run)
    if not rundir.is_finished():
        raise _Unreadable(NO_METRICS)
    try:
        metrics = rundir.metrics()
        overrides = rundir.parsed_overrides()
    except ConfigError as err:
        raise _Unreadable(str(err)) from err
    return {o.key: o.value for o in overrides if not _ignored(o.key, o.value)}, metrics


def _ignored(key: str, value: str) -> bool:
    """Overrides that do not change a run's result: the seed, resuming, Hydra's own keys."""
    return key == "seed" or (key, value) in _IGNORED or key.startswith(("hydra.", "hydra/"))


# --- summarising ------------------------------------------------------------------------------


def _row(overrides: dict[str, str], runs: list[Path], read: dict[Path, _Run]) -> Row:
    values: dict[str, list[float]] = {}
    for _, metrics in read.values():
        for name, value in metrics.items():
            values.setdefault(name, []).append(value)
    return Row(
        overrides, tuple(sorted(runs, key=_natural)), {m: _stat(v) for m, v in values.items()}
    )


def _stat(values: list[float]) -> Stat:
    n = len(values)
    mean = math.fsum(values) / n
    if n < 2:
        return Stat(mean, None, n)
    if not math.isfinite(mean):
        return Stat(mean, math.nan, n)
    return Stat(mean, math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1)), n)


def _split_overrides(runs: Iterable[_Run]) -> tuple[list[str], dict[str, str]]:
    """Override keys that vary across runs (in first-seen order) and the constant ones."""
    overrides = [o for o, _ in runs]
    keys = _union(k for o in overrides for k in o)
    varying = [k for k in keys if len({o.get(k) for o in overrides}) > 1]
    constant = {k: overrides[0][k] for k in keys if k not in varying}
    return varying, constant


def _sorted(
    rows: list[Row], columns: list[str], metrics: list[str], by: str | None, descending: bool
) -> list[Row]:
    """Rows by metric mean or override value (rows without one last), ties by overrides."""
    keys = _union([*columns, *(k for r in rows for k in r.overrides)])
    if by is not None and by not in metrics and by not in keys:
        raise ConfigError(
            f"--sort {by!r} is neither a metric nor an override key; "
            f"metrics: {', '.join(metrics) or '(none)'}; overrides: {', '.join(keys) or '(none)'}"
        )
    missing = (2, 0.0, "")  # rows without an override sort after those with one
    rows = sorted(rows, key=lambda r: [_value_key(r.overrides.get(c)) or missing for c in columns])
    if by is None:
        return rows[::-1] if descending else rows

    def key(row: Row) -> object:
        if by in metrics:
            return _mean_key(row.stats.get(by))
        return _value_key(row.overrides.get(by))

    present = [r for r in rows if key(r) is not None]
    return sorted(present, key=key, reverse=descending) + [r for r in rows if key(r) is None]


def _mean_key(stat: Stat | None) -> float | None:
    return None if stat is None or math.isnan(stat.mean) else stat.mean


def _value_key(value: str | None) -> tuple[int, float, str] | None:
    """Numbers numerically, then strings; None for a missing value."""
    if value is None:
        return None
    try:
        return (0, float(value), value)
    except ValueError:
        return (1, 0.0, value)


def _natural(path: Path) -> list[tuple[int, int | str]]:
    """Sort key that puts sweep job ``10`` after ``9``."""
    return [(0, int(t)) if t.isdigit() else (1, t) for t in re.split(r"(\d+)", path.name)]


def _matches(metric: str, pattern: str) -> bool:
    return fnmatch.fnmatchcase(metric, pattern) or metric.startswith(pattern.rstrip("/") + "/")


def _union(items: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(items))


# --- formatting -------------------------------------------------------------------------------


def _notes(table: Table) -> list[str]:
    runs = sum(r.n for r in table.rows)
    count = f"{_plural(runs, 'run')} in {_plural(len(table.rows), 'row')}"
    lines = [f"{count}; metrics are mean ± std over seeds (n runs)."]
    if table.constant:
        lines.append("Constant: " + " ".join(f"{k}={v}" for k, v in table.constant.items()))
    if table.skipped:
        reasons = _union(table.skipped.values())
        for reason in reasons:
            dirs = [str(p) for p, r in table.skipped.items() if r == reason]
            lines.append(f"Skipped {len(dirs)} run(s), {reason}: {', '.join(dirs)}")
    return lines


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _override_cells(row: Row, columns: list[str]) -> list[str]:
    return [row.overrides.get(c, "—").replace("|", "\\|") for c in columns]


def _stat_cells(row: Row, metrics: list[str]) -> list[str]:
    cells = []
    for metric in metrics:
        stat = row.stats.get(metric)
        text = "—" if stat is None else format_stat(stat)
        cells.append(text if stat is None or stat.n == row.n else f"{text} (n={stat.n})")
    return cells


def _number_text(x: float) -> str:
    """Four significant digits, fixed-point where that stays short."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    magnitude = math.floor(math.log10(abs(x)))
    if -4 <= magnitude < 7:
        return f"{x:.{max(0, 3 - magnitude)}f}"
    return f"{x:.3e}"


def _md_line(cells: list[str], widths: list[int], aligns: list[str]) -> str:
    padded = [
        c.rjust(w) if a.endswith(":") else c.ljust(w)
        for c, w, a in zip(cells, widths, aligns, strict=True)
    ]
    return "| " + " | ".join(padded) + " |"


def _csv_stat(stat: Stat | None) -> list[object]:
    if stat is None:
        return ["", "", 0]
    return [repr(stat.mean), "" if stat.std is None else repr(stat.std), stat.n]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robossl report",
        description="Summarise run and sweep dirs as one table: one row per override set "
        "(seed removed), metrics as mean ± std over seeds. Reads metrics.json and "
        ".hydra/overrides.yaml; writes nothing into the run dirs.",
    )
    parser.add_argument("dirs", nargs="+", metavar="DIR", help="run dirs or sweep dirs")
    parser.add_argument("--format", choices=["md", "csv"], default="md", help="default: md")
    parser.add_argument(
        "--metric",
        action="extend",
        nargs="+",
        metavar="M",
        help="metrics to show: names, prefixes (eval/ggik.accuracy) or globs (eval/*/success); "
        "comma-separated lists work too; default all",
    )
    parser.add_argument(
        "--sort", metavar="M", help="metric or override key to sort by; default the first metric"
    )
    parser.add_argument("--desc", action="store_true", help="sort largest first")
    return parser


if __name__ == "__main__":
    sys.exit(main())
