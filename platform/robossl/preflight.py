"""Checks of a command line that Hydra would report late, silently, or as a traceback.

Run by the CLI before Hydra composes anything:

- a config-group selection that names no option (``model=exampel``,
  ``experiment=example/quik``, ``hparams_search=example_optna``) or a shadowed one is one
  error with the close names;
- an output folder that cannot be created (``paths.output_root``, ``hydra.run.dir``,
  ``hydra.sweep.dir``) is one error naming the key, before a run dir is made.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from robossl.configs import check_option, groups
from robossl.errors import ConfigError

__all__ = ["check_command_line"]

_OUTPUT_KEYS = ("paths.output_root", "hydra.run.dir", "hydra.sweep.dir")


def check_command_line(args: list[str]) -> None:
    """Check the overrides among ``args`` (Hydra's own flags are left to Hydra).

    Raises:
        ConfigError: an unknown or shadowed group option, or an output folder that cannot
            be written.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    lines = [a for a in args if "=" in a and not a.startswith("-")]
    try:
        overrides = OverridesParser.create().parse_overrides(lines)
    except HydraException:
        return  # a malformed override: Hydra's own message points at the character
    known = groups() - {"hydra"}
    outputs: dict[str, str] = {}
    for override in overrides:
        key = override.key_or_group
        if override.is_delete():
            continue
        if key in known and not override.package:
            for option in _options(override.value()):
                check_option(key, option)
        elif key in _OUTPUT_KEYS and isinstance(override.value(), str):
            outputs[key] = override.value()
    outputs.setdefault("paths.output_root", os.environ.get("ROBOSSL_OUTPUTS", "outputs"))
    for key, value in outputs.items():
        if "${" not in value:
            check_writable(Path(value).expanduser(), key)


def _options(value: Any) -> Iterable[str]:
    """The options a group override selects: one, a list, or the choices of a sweep."""
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    if isinstance(value, list):
        return [str(v) for v in value]
    choices = getattr(value, "list", None)  # ChoiceSweep: model=a,b
    return [str(c) for c in choices] if isinstance(choices, list) else []


def check_writable(path: Path, key: str) -> None:
    """Raise unless ``path`` exists as a writable folder or can be created as one.

    The check makes (and removes) a temporary folder at the deepest existing level, which
    is what the run will do; permission bits alone say nothing for root.
    """
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(
            f"`{key}={path}`: {existing} is a file, so no folder can be made there. Choose "
            f"another location for the run's outputs."
        )
    try:
        probe = tempfile.mkdtemp(prefix=".robossl-write-check-", dir=existing)
    except OSError as exc:
        raise ConfigError(
            f"`{key}={path}`: cannot write in {existing} ({exc.strerror or exc}). Choose a "
            f"writable location for the run's outputs, e.g. `{key}=$HOME/robossl-outputs`."
        ) from exc
    shutil.rmtree(probe, ignore_errors=True)
