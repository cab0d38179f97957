"""Suite-wide settings: headless rendering and one intra-op thread per test worker.

The suite runs as two xdist workers on two cores; a second torch thread per worker only
adds contention (3-5x slower small ops here). Subprocesses inherit both variables.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402  (after the thread setting, which torch reads at import)

torch.set_num_threads(1)
