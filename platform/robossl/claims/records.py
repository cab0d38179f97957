"""Measurements a reader can trace: small committed extracts of the runs that tested a claim.

``robossl claims record <run dir>`` keeps, per claim the run measured, only the metrics its
rule reads, with each run's overrides and provenance (the command, the commit, the date, the
machine's cores and load, wall and CPU time; :mod:`robossl.provenance`). The extract goes to
``<plugin's claims package>/records/<claim id>.json`` and is committed with the plugin, so
``robossl claims`` decides every verdict from files in the repository, not from runs that
have long been deleted.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from robossl.claims.declared import Claim, PluginClaims
from robossl.claims.rules import matching_keys
from robossl.errors import ConfigError
from robossl.io import atomic_write
from robossl.provenance import read_provenance
from robossl.rundir import RunDir

__all__ = ["Record", "finished_runs", "read_record", "record_runs"]


@dataclass(frozen=True)
class Record:
    """A claim's recorded measurement: one entry per run (a sweep's seeds are several)."""

    claim: str
    recorded: str
    runs: tuple[dict[str, Any], ...]

    def metrics(self) -> list[dict[str, float]]:
        """Each run's recorded metrics (``null`` read back as NaN)."""
        return [
            {k: float("nan") if v is None else float(v) for k, v in run["metrics"].items()}
            for run in self.runs
        ]

    def measured_by(self) -> str:
        """The command, commit and date of the first run, as a table cell."""
        first = self.runs[0]
        prov = first.get("provenance") or {}
        command = " ".join(prov.get("command") or ["robossl", *first.get("overrides", [])])
        commit = (prov.get("commit") or "unknown commit")[:7]
        commit += "+changes" if prov.get("dirty") else ""
        date = (prov.get("started") or self.recorded)[:10]
        extra = f", {len(self.runs)} runs" if len(self.runs) > 1 else ""
        return f"`{command}` ({commit}, {date}{extra})"


def finished_runs(path: Path) -> list[RunDir]:
    """``path`` if it is a finished run, else the finished runs below it (a sweep's jobs).

    Raises:
        ConfigError: no finished run is there.
    """
    top = RunDir(path)
    if top.is_finished():
        return [top]
    runs = sorted((RunDir(p.parent) for p in path.rglob("metrics.json")), key=lambda r: str(r.path))
    if not runs:
        raise ConfigError(
            f"{path} holds no finished run (no metrics.json in it or below it). Pass the run "
            f"dir a `robossl ...` command printed, or a multirun dir of finished jobs."
        )
    return runs


def read_record(path: Path) -> Record | None:
    """The record at ``path``, None when there is none.

    Raises:
        ConfigError: the file exists but is not a record (say which file, and how to redo it).
    """
    if not path.is_file():
        return None
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        return Record(raw["claim"], raw["recorded"], tuple(raw["runs"]))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(
            f"{path} is not a claim record ({exc}); delete it and run `robossl claims record "
            f"<run dir>` again."
        ) from exc


def record_runs(
    runs: list[RunDir], plugins: tuple[PluginClaims, ...], only: set[str] | None = None
) -> list[tuple[PluginClaims, Claim, Path]]:
    """Write a record for every claim (or every claim in ``only``) these runs measured.

    A claim is measured when every run holds every metric its rule reads and has the config
    its ``when`` names. Each record is written atomically, so a failed write leaves the
    previous one.

    Raises:
        ConfigError: a claim in ``only`` is unknown or these runs do not measure it, or they
            measure none at all (the message lists what each claim reads).
    """
    metrics = [run.metrics() for run in runs]
    configs = [run.config() for run in runs]
    known = {p.qualified(c): (p, c) for p in plugins for c in p.claims}
    unknown = sorted((only or set()) - set(known))
    if unknown:
        raise ConfigError(
            f"Unknown claim(s) {', '.join(unknown)}. Claims: {', '.join(sorted(known))}."
        )
    chosen = [known[name] for name in sorted(only)] if only else list(known.values())
    measured = [
        (p, c)
        for p, c in chosen
        if all(c.rule.measurable(m) for m in metrics) and all(map(c.applies_to, configs))
    ]
    missing = [p.qualified(c) for p, c in chosen if (p, c) not in measured]
    if only and missing:
        raise ConfigError(
            f"The runs in {runs[0].path.parent} do not measure {', '.join(missing)}: "
            + "; ".join(_reads(known[name][1], name) for name in missing)
        )
    if not measured:
        raise ConfigError(
            f"No declared claim is measured by {', '.join(str(r.path) for r in runs)}. "
            "Each claim reads: " + "; ".join(_reads(c, n) for n, (_, c) in known.items())
        )
    now = datetime.now(UTC).isoformat(timespec="seconds")
    written = []
    for plugin, claim in measured:
        entries = [_entry(run, m, claim) for run, m in zip(runs, metrics, strict=True)]
        body = {"claim": plugin.qualified(claim), "recorded": now, "runs": entries}
        path = plugin.records / f"{claim.id}.json"
        atomic_write(path, json.dumps(body, indent=2, sort_keys=False) + "\n")
        written.append((plugin, claim, path))
    return written


def _entry(run: RunDir, metrics: dict[str, float], claim: Claim) -> dict[str, Any]:
    patterns = claim.rule.metric_patterns()
    keys = sorted({k for p in patterns for k in matching_keys(p, metrics).values()})
    return {
        "run": run.path.name,
        "overrides": run.overrides(),
        "provenance": read_provenance(run.provenance_file),
        "metrics": {k: None if math.isnan(metrics[k]) else metrics[k] for k in keys},
    }


def _reads(claim: Claim, name: str) -> str:
    patterns = claim.rule.metric_patterns()
    reads = f"{name} reads {', '.join(patterns) if patterns else 'nothing (untested)'}"
    return f"{reads} from runs with {claim.describe_when()}" if claim.when else reads
