"""Restore the NumPy aliases that urdfpy still uses (``np.float`` and kin, removed in 1.24).

The authors' data generation imports ``urdfpy``, whose module bodies read ``np.float``,
``np.int`` and the like at import time; on a NumPy without them the import fails. Import
this module first (the benchmarks in this folder do) and the old names point at what they
always meant. ``--check`` imports the authors' packages the way the benchmarks do.
"""

from __future__ import annotations

import sys

import numpy as np

#: NumPy's removed aliases and the builtins they stood for.
REMOVED = {
    "float": float,
    "int": int,
    "bool": bool,
    "complex": complex,
    "object": object,
    "str": str,
}

for _name, _type in REMOVED.items():
    if _name not in np.__dict__:
        setattr(np, _name, _type)

if __name__ == "__main__" and "--check" in sys.argv:
    import generative_graphik.model  # noqa: F401
    import generative_graphik.utils.dataset_generation  # noqa: F401
    import urdfpy  # noqa: F401

    print("the authors' packages import")
