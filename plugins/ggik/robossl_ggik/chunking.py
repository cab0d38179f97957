"""How many node pairs the GGIK decoder processes at once on a CPU: measured, then remembered.

Sampling pushes ``(pairs, width)`` edge tensors through every EGNN layer; the chunk of
pairs per pass decides whether they stay in cache or stream from memory, and how many
small matmuls pay their overhead. No rule read off the cache sizes held across CPUs: half
the per-core L2 at the MLP width was 1.23x faster than a fixed 16,384 pairs for one goal on
a 2 MiB L2 but 0.85x for 1,024 samples, and on a 512 KiB L2 it cost 1.6x against 2,048
pairs (``plugins/ggik/docs/benchmarks/sampling.md``). So the first CPU sampling call of a
network width on a machine times the real decoder over :data:`CANDIDATES` and keeps the
fastest (:func:`calibrated_chunk`); the choice is stored in a small JSON file per machine
(CPU model, L2 size, torch threads), width and dtype, and every later call, in any
process, reads it back. Kept apart from the network (``model.py``), which supplies the
timing and asks for a chunk.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import torch

from robossl.io import atomic_write

__all__ = [
    "CACHE_ENV",
    "CANDIDATES",
    "calibrated_chunk",
    "calibration_file",
    "l2_cache_bytes",
    "machine_key",
    "sweep",
]

#: Node pairs per decoder pass that a calibration times (a Panda graph has 18^2 = 324).
CANDIDATES = (256, 1024, 2048, 4096, 8192, 16384)
#: Environment variable naming the calibration file (tests point it at a temporary one).
CACHE_ENV = "ROBOSSL_GGIK_CHUNK_CACHE"
#: Interleaved timing rounds per candidate (the best is kept: other jobs only add time).
ROUNDS = 2
_FORMAT = 1
#: Chunks measured in this process that could not be written (a read-only cache folder).
_UNSAVED: dict[tuple[Path, str], int] = {}


def calibration_file() -> Path:
    """Where calibrations live: ``$ROBOSSL_GGIK_CHUNK_CACHE``, else the user's cache folder.

    The dataset cache (``paths.cache_dir``) belongs to a run's config, and ``solve`` runs
    without one, so the file sits in ``$XDG_CACHE_HOME/robossl`` (``~/.cache/robossl``).
    """
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "robossl" / "ggik_chunks.json"


def machine_key(width: int, dtype: torch.dtype) -> str:
    """What a measured chunk depends on: CPU model, per-core L2, torch threads, width, dtype."""
    return (
        f"cpu={cpu_model()}|l2={l2_cache_bytes()}|threads={torch.get_num_threads()}"
        f"|width={width}|dtype={str(dtype).removeprefix('torch.')}"
    )


def calibrated_chunk(key: str, measure: Callable[[int], float]) -> int:
    """The stored chunk for ``key``, or the fastest of :func:`sweep` stored under it.

    ``measure(pairs)`` returns the seconds per graph of decoding with chunks of ``pairs``
    node pairs. A file that cannot be read (absent, damaged, another format) counts as
    empty; one that cannot be written leaves the measured chunk in use for this process.
    """
    path = calibration_file()
    known = _read_entries(path).get(key)
    if known is not None:
        return known["chunk_edges"]
    if (path, key) in _UNSAVED:
        return _UNSAVED[path, key]
    times = sweep(measure)
    best = min(times, key=times.get)
    entries = _read_entries(path)
    entries[key] = {
        "chunk_edges": best,
        "seconds_per_graph": {str(k): v for k, v in times.items()},
        "measured_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    text = json.dumps({"format": _FORMAT, "entries": entries}, indent=2, sort_keys=True)
    try:
        atomic_write(path, text + "\n")
    except OSError:  # a read-only home: kept for this process, measured again in the next
        _UNSAVED[path, key] = best
    return best


def sweep(measure: Callable[[int], float], candidates=CANDIDATES, rounds=ROUNDS) -> dict:
    """Seconds per graph of each candidate chunk, best of interleaved ``rounds``."""
    measure(candidates[0])  # warm the allocator and the kernels once
    best: dict[int, float] = {}
    for _ in range(rounds):
        for pairs in candidates:
            best[pairs] = min(best.get(pairs, float("inf")), measure(pairs))
    return best


def _read_entries(path: Path) -> dict[str, dict]:
    """The file's usable entries (read on every call: a few hundred bytes, and a file that
    another process or a person changed is seen at once)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        entries = data["entries"] if data.get("format") == _FORMAT else {}
        return {
            k: v
            for k, v in entries.items()
            if isinstance(v, dict)
            and isinstance(v.get("chunk_edges"), int)
            and v["chunk_edges"] > 0
        }
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


@functools.cache
def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``), else what ``platform`` reports."""
    try:
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


@functools.cache
def l2_cache_bytes(sysfs: Path = Path("/sys/devices/system/cpu/cpu0/cache")) -> int:
    """Per-core L2 size from Linux sysfs; 1 MiB where it cannot be read (other OSes)."""
    units = {"K": 1 << 10, "M": 1 << 20}
    for index in sorted(sysfs.glob("index*")):
        try:
            if (index / "level").read_text().strip() != "2":
                continue
            size = (index / "size").read_text().strip()  # e.g. "2048K"
            return int(size.rstrip("KM")) * units.get(size[-1:], 1)
        except (OSError, ValueError):
            continue
    return 1 << 20
