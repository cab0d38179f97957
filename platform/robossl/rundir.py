"""One model of a run directory: where everything of a run lives, and how it is read back.

A run dir, as the runner writes it::

    .hydra/overrides.yaml   the command-line overrides (Hydra writes it)
    checkpoints/last.ckpt   the latest state (every epoch end, on SIGTERM/Ctrl-C, timed saves)
    checkpoints/best.ckpt   the best epoch by ``monitor``
    tensorboard/            event files
    provenance.json         the command, commit, machine, load, wall and CPU time
    metrics.json            flat floats; written last, so its presence means "finished"
    headline.json           the names of the metrics each evaluator puts first
    results.md              the same metrics as a table, with the command
    <evaluator>/            each evaluator's tables and figures

``resume``, ``report`` and ``results`` read and write through this type only, and parse
overrides with Hydra's own parser, so ``+key``, ``~key`` and ``key@pkg`` mean what they mean
to Hydra.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from robossl.errors import ConfigError

__all__ = ["Override", "RunDir", "parse_overrides"]


@dataclass(frozen=True)
class Override:
    """One command-line override as Hydra reads it.

    Attributes:
        key: the config key or group, with ``@package`` where given (``+``/``++`` dropped,
            ``~`` kept, since deleting a key is not the same run as setting it).
        value: the value as written (``""`` for a deletion).
        text: the override exactly as given.
    """

    key: str
    value: str
    text: str


def parse_overrides(lines: list[str]) -> list[Override]:
    """Overrides parsed by Hydra's ``OverridesParser``.

    Raises:
        ConfigError: a line is not a valid override.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides([str(line) for line in lines])
    except HydraException as exc:
        raise ConfigError(f"Cannot read the overrides {lines}: {exc}") from exc
    out = []
    for item in parsed:
        key = item.key_or_group + (f"@{item.package}" if item.package else "")
        if item.is_delete():
            key = f"~{key}"
        value = "" if item.is_delete() else item.input_line.partition("=")[2]
        out.append(Override(key, value, item.input_line))
    return out


@dataclass(frozen=True)
class RunDir:
    """The files of one run, by role."""

    path: Path

    @property
    def overrides_file(self) -> Path:
        return self.path / ".hydra" / "overrides.yaml"

    @property
    def config_file(self) -> Path:
        """The run's composed config, as Hydra saved it."""
        return self.path / ".hydra" / "config.yaml"

    @property
    def checkpoints(self) -> Path:
        return self.path / "checkpoints"

    @property
    def last_checkpoint(self) -> Path:
        return self.checkpoints / "last.ckpt"

    @property
    def best_checkpoint(self) -> Path:
        return self.checkpoints / "best.ckpt"

    @property
    def metrics_file(self) -> Path:
        return self.path / "metrics.json"

    @property
    def results_file(self) -> Path:
        return self.path / "results.md"

    @property
    def provenance_file(self) -> Path:
        return self.path / "provenance.json"

    @property
    def tensorboard(self) -> Path:
        return self.path / "tensorboard"

    def discard(self) -> None:
        """Remove this run dir (a run that failed on a mistake before producing anything),
        and the ``runs/`` and output folders above it when that leaves them empty."""
        import shutil

        shutil.rmtree(self.path, ignore_errors=True)
        for parent in list(self.path.parents)[:2]:
            try:
                parent.rmdir()  # only ever removes an empty folder
            except OSError:
                break

    @property
    def headline_file(self) -> Path:
        return self.path / "headline.json"

    def headline(self) -> list[str]:
        """The names of the run's headline metrics (empty when it recorded none)."""
        try:
            names = json.loads(self.headline_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return []
        return [str(n) for n in names] if isinstance(names, list) else []

    def is_run(self) -> bool:
        """Whether this folder is a run dir (it has metrics.json or .hydra/)."""
        return self.metrics_file.is_file() or (self.path / ".hydra").is_dir()

    def is_finished(self) -> bool:
        """Whether the run got to the end: ``metrics.json`` is written last."""
        return self.metrics_file.is_file()

    def overrides(self) -> list[str]:
        """The run's command-line overrides as written (``[]`` when there are none).

        Raises:
            ConfigError: ``.hydra/overrides.yaml`` is not a readable list.
        """
        if not self.overrides_file.is_file():
            return []
        items = _read_yaml(self.overrides_file) or []
        if not isinstance(items, list):
            raise ConfigError(f"{self.overrides_file} is not a list of key=value strings")
        return [str(item) for item in items]

    def config(self) -> dict:
        """The run's composed config (``{}`` when Hydra saved none).

        Raises:
            ConfigError: ``.hydra/config.yaml`` is not a readable mapping.
        """
        if not self.config_file.is_file():
            return {}
        config = _read_yaml(self.config_file) or {}
        if not isinstance(config, dict):
            raise ConfigError(f"{self.config_file} is not a mapping")
        return config

    def parsed_overrides(self) -> list[Override]:
        """:meth:`overrides`, parsed by Hydra."""
        return parse_overrides(self.overrides())

    def metrics(self) -> dict[str, float]:
        """``metrics.json`` as floats (``null`` read back as NaN).

        Raises:
            ConfigError: the file is missing or not a mapping of names to numbers.
        """
        try:
            raw = json.loads(self.metrics_file.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{self.metrics_file} is not readable JSON ({exc})") from exc
        if not isinstance(raw, dict):
            raise ConfigError(f"{self.metrics_file} is not a mapping of metric names to numbers")
        return {
            str(k): math.nan if v is None else float(v)
            for k, v in raw.items()
            if v is None or (isinstance(v, int | float) and not isinstance(v, bool))
        }

    def resume_overrides(self, extra: list[str]) -> list[str]:
        """The overrides that continue this run in place: its own, ``ckpt=last``, its dir.

        ``extra`` overrides win over the run's own ones of the same key.

        Raises:
            ConfigError: not a run dir, or no ``last.ckpt`` to resume from.
        """
        if not self.overrides_file.is_file():
            raise ConfigError(
                f"{self.path} is not a robossl run dir (no .hydra/overrides.yaml). Give the folder "
                f"that a run printed as 'Results in ...'."
            )
        if not self.last_checkpoint.is_file():
            raise ConfigError(
                f"{self.path} has no checkpoints/last.ckpt to resume from (the run stopped before "
                f"its first epoch ended). Start it again instead."
            )
        replaced = {o.key.lstrip("~") for o in parse_overrides(extra)} | {"ckpt", "hydra.run.dir"}
        kept = [o.text for o in self.parsed_overrides() if o.key.lstrip("~") not in replaced]
        return [*kept, "ckpt=last", f"hydra.run.dir={self.path}", *extra]


def _read_yaml(path: Path):
    """``path`` parsed as YAML.

    Raises:
        ConfigError: the file cannot be read or is not YAML.
    """
    import yaml

    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path} is not readable YAML ({exc})") from exc
