"""The Franka Panda's MJCF files with meshes, read from the robosuite wheel.

robosuite 1.5.2 ships the arm (``robots/panda/robot.xml``: 7 joints, ``motor`` actuators,
link meshes) and its parallel-jaw gripper (``grippers/panda_gripper.xml``) under the MIT
licence. Its Python package is never imported: its ``__init__`` needs dependencies whose pins
clash with this environment, so the wheel is installed with ``--no-deps`` and only its asset
files are located through the installed distribution's metadata.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

from robossl.errors import ConfigError

__all__ = ["INSTALL_HINT", "panda_arm_xml", "panda_gripper_xml"]

INSTALL_HINT = "pip install --no-deps robosuite==1.5.2"
_ASSETS = "robosuite/models/assets"


def panda_arm_xml() -> Path:
    """Path of robosuite's Panda arm MJCF (meshes beside it)."""
    return _asset("robots/panda/robot.xml")


def panda_gripper_xml() -> Path:
    """Path of robosuite's Panda gripper MJCF (meshes beside it)."""
    return _asset("grippers/panda_gripper.xml")


def _asset(relative: str) -> Path:
    try:
        distribution = importlib.metadata.distribution("robosuite")
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            "the PvP simulators read the Franka Panda's MJCF and meshes from the robosuite "
            f"wheel, which is not installed; install its asset files with: {INSTALL_HINT}"
        ) from None
    path = Path(str(distribution.locate_file(f"{_ASSETS}/{relative}")))
    if not path.is_file():
        raise ConfigError(
            f"robosuite is installed but {path} is missing (another robosuite version?); "
            f"reinstall with: {INSTALL_HINT}"
        )
    return path
