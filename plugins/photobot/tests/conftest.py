"""Shared setup of the PhotoBot tests: headless MuJoCo rendering before any simulator import."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
