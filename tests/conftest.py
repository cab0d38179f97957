"""Suite-wide settings: headless rendering, and no stray outputs in the repo."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
