"""Where and how a run was measured: the commit, the machine, its load, the time it took.

A figure in a results doc is only as good as the record of the run behind it. The runner
starts a :class:`Provenance` when a run starts and writes ``provenance.json`` into the run
dir when it ends (before ``metrics.json``), so ``robossl claims record`` can say which code,
on how many cores under what load, for how much wall and CPU time, measured a claim.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from robossl.io import atomic_write

__all__ = ["Provenance", "read_provenance", "source_commit"]


@dataclass(frozen=True)
class Provenance:
    """A run's provenance, taken when the run starts (:meth:`start`).

    Attributes:
        command: the command line as typed (``robossl`` and its arguments).
        commit: the source tree's git commit (None outside a git checkout, e.g. a wheel).
        dirty: whether that tree had uncommitted changes to tracked files.
        started: ISO date and time (UTC).
        cores: the CPU cores this process may use.
        machine: the architecture and CPU model.
        load_start: the 1-minute load average when the run started.
    """

    command: list[str]
    commit: str | None
    dirty: bool | None
    started: str
    cores: int
    machine: str
    load_start: float
    wall_start: float = field(repr=False)

    @classmethod
    def start(cls) -> Provenance:
        """The provenance of the run this process starts now."""
        commit, dirty = source_commit()
        return cls(
            command=["robossl", *sys.argv[1:]],
            commit=commit,
            dirty=dirty,
            started=datetime.now(UTC).isoformat(timespec="seconds"),
            cores=len(os.sched_getaffinity(0)),
            machine=f"{platform.machine()} {_cpu_model()}",
            load_start=round(os.getloadavg()[0], 2),
            wall_start=time.perf_counter(),
        )

    def finished(self) -> dict[str, Any]:
        """Everything above plus the load at the end, wall seconds and CPU seconds (this
        process and the child processes it has waited for: data and simulation workers)."""
        record = {k: v for k, v in asdict(self).items() if k != "wall_start"}
        own = resource.getrusage(resource.RUSAGE_SELF)
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime
        record |= {
            "load_end": round(os.getloadavg()[0], 2),
            "wall_s": round(time.perf_counter() - self.wall_start, 3),
            "cpu_s": round(cpu, 3),
        }
        return record

    def write(self, path: Path) -> None:
        """``provenance.json`` at ``path``, atomically."""
        atomic_write(path, json.dumps(self.finished(), indent=2) + "\n")


def read_provenance(path: Path) -> dict[str, Any] | None:
    """A run's ``provenance.json``, or None for a run written before runs recorded one."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def source_commit() -> tuple[str | None, bool | None]:
    """The git commit of the checkout this package runs from, and whether it has changes."""
    here = Path(__file__).resolve().parent
    try:
        head = _git(here, "rev-parse", "HEAD")
        dirty = bool(_git(here, "status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None, None
    return head, dirty


def _git(cwd: Path, *args: str) -> str:
    out = subprocess.run(
        ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=True
    )
    return out.stdout.strip()


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"
