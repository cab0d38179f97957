"""How many node pairs the GGIK decoder processes at once on a CPU: sized to the L2 cache.

Sampling pushes ``(pairs, width)`` edge tensors through every EGNN layer; the chunk of
pairs per pass decides whether they stay in the per-core L2 cache or stream from memory.
Kept apart from the network (``model.py``), which only asks for a chunk size.
"""

from __future__ import annotations

import functools
from pathlib import Path

__all__ = ["cache_sized_chunk", "l2_cache_bytes"]


def cache_sized_chunk(width: int, dtype_bytes: int = 4, l2_bytes: int | None = None) -> int:
    """Node pairs per decoder chunk on a CPU: one ``(pairs, width)`` tensor in half of L2.

    Each EGNN layer streams several edge tensors of the MLP width through LayerNorm and
    SiLU; once one outgrows the per-core L2 cache those passes run at memory speed. Half
    the cache leaves room for the next tensor and the weights. Measured at the authors'
    widths (MLP 128) on a 2 MiB L2 (``plugins/ggik/benchmarks/sampling.py``): against the earlier
    fixed 16,384 pairs, 1.1-1.9x the sol/s on a loaded machine and 1.23x for one goal on a
    quiet one, but 0.85-0.94x for 64 goals or 1,024 samples on a quiet one.
    ``l2_bytes`` defaults to this host's per-core L2 (:func:`l2_cache_bytes`).
    """
    l2 = l2_cache_bytes() if l2_bytes is None else l2_bytes
    return max(1, l2 // 2 // (width * dtype_bytes))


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
