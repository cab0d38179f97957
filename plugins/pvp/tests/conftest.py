"""Shared setup of the PvP tests: headless MuJoCo rendering before any simulator import."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
