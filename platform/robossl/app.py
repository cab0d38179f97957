"""The Hydra application: composes ``pkg://robossl.conf`` and runs :func:`robossl.runner.run`."""

from __future__ import annotations

import sys
from typing import Any

import hydra
from hydra.errors import CompactHydraException

from robossl.errors import ConfigError, PluginError, RobosslError, RunInterrupted


class RunFailed(CompactHydraException):
    """A user-fixable failure of a run; Hydra prints its message without a traceback."""


@hydra.main(version_base="1.3", config_path="pkg://robossl.conf", config_name="config")
def hydra_main(cfg: Any) -> float | None:
    """Run one job of a run or sweep and return its optimized metric to the sweeper."""
    from robossl.runner import run

    try:
        return run(cfg)
    except RunInterrupted as exc:
        # A signal stops the whole process, a sweep included: SystemExit passes through
        # Hydra's launchers, which would otherwise go on with the next job.
        print(f"robossl: {exc}", file=sys.stderr)
        raise SystemExit(128 + exc.signal) from None
    except (ConfigError, PluginError) as exc:
        if not _is_sweep():
            # One paragraph and status 2, without Hydra's "Error executing job" line.
            print(f"robossl: error: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        raise RunFailed(f"robossl: {type(exc).__name__}: {exc}") from None
    except RobosslError as exc:
        raise RunFailed(f"robossl: {type(exc).__name__}: {exc}") from None


def _is_sweep() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
