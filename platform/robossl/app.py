"""The Hydra application: composes ``pkg://robossl.conf`` and runs :func:`robossl.runner.run`."""

from __future__ import annotations

from typing import Any

import hydra
from hydra.errors import CompactHydraException

from robossl.errors import RobosslError


class RunFailed(CompactHydraException):
    """A user-fixable failure of a run; Hydra prints its message without a traceback."""


@hydra.main(version_base="1.3", config_path="pkg://robossl.conf", config_name="config")
def hydra_main(cfg: Any) -> float | None:
    """Run one job of a run or sweep and return its optimized metric to the sweeper."""
    from robossl.runner import run

    try:
        return run(cfg)
    except RobosslError as exc:
        raise RunFailed(f"robossl: {type(exc).__name__}: {exc}") from None
