"""Running the real ``robossl`` CLI in subprocesses that see chosen plugin folders, and
installing plugin distributions into such folders."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROBOSSL = [sys.executable, "-m", "robossl.cli"]


def env_with(*sites: Path, **extra: str) -> dict[str, str]:
    """The environment of a CLI subprocess that sees the given plugin folders."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*map(str, sites), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def robossl(args: list[str], cwd: Path, *sites: Path, timeout: float = 300, **extra: str):
    """Run the real CLI in a subprocess; returns the CompletedProcess (text)."""
    return subprocess.run(
        [*ROBOSSL, *args],
        cwd=cwd,
        env=env_with(*sites, ROBOSSL_CACHE=str(cwd / "cache"), **extra),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def pip_install_target(project: Path, target: Path) -> None:
    """Build ``project`` and install it (no dependencies) into ``target``."""
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(project),
        ],
        check=True,
        capture_output=True,
    )
