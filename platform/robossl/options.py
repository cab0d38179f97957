"""The run's own top-level keys (``seed``, ``fit``, ``ckpt``, ...), checked before anything runs.

Keys a command line adds with ``+`` are checked here too: Hydra creates whatever ``+key=value``
names, so a misspelt ``+seeed=3`` or ``+evaluators.acuracy.num_problems=20`` would otherwise
run as if it were not there.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from functools import cache
from typing import Any, Literal

from robossl.errors import ConfigError
from robossl.validation import PositiveFloat, PositiveInt, check_kwargs


@dataclass(frozen=True)
class RunOptions:
    """Top-level keys of ``conf/config.yaml`` that the runner reads (docs/configs.md).

    Attributes:
        seed: seed of everything (data, initialisation, evaluators).
        fit: false runs the evaluators only.
        ckpt: None, ``last`` (resume this run dir) or the path of a checkpoint to evaluate.
        init_weights: a checkpoint whose weights a new training run starts from.
        optimized_metric: the metric returned to sweepers.
        monitor: the metric ``best.ckpt`` tracks (None: keep the latest only).
        monitor_mode: whether a smaller or larger ``monitor`` is better.
        threads: CPU threads of this job, or ``auto`` (see :mod:`robossl.threads`).
        on_nonfinite: what a NaN/inf training loss does: warn, or stop the run.
        checkpoint_every_minutes: also save ``last.ckpt`` this often during an epoch.
        matmul_precision: ``torch.set_float32_matmul_precision`` for the run: ``highest``
            (exact float32), ``high`` (TF32 on GPUs that have it) or ``medium`` (bfloat16).
        note: one line the run's summary ends with (a quick experiment says it is sized
            to run, not to reproduce, and where the paper-size command is).
    """

    seed: int
    fit: bool = True
    ckpt: str | None = None
    init_weights: str | None = None
    optimized_metric: str | None = None
    monitor: str | None = None
    monitor_mode: Literal["min", "max"] = "min"
    threads: PositiveInt | Literal["auto"] = "auto"
    on_nonfinite: Literal["warn", "stop"] = "warn"
    checkpoint_every_minutes: PositiveFloat | None = None
    matmul_precision: Literal["highest", "high", "medium"] = "highest"
    note: str | None = None


def read_options(cfg: Any) -> RunOptions:
    """The top-level keys of ``cfg`` as :class:`RunOptions`.

    Raises:
        ConfigError: a key has a value of the wrong type, naming the key and what it takes.
    """
    values = {f.name: cfg.get(f.name) for f in fields(RunOptions) if f.name in cfg}
    if "seed" not in values:
        values["seed"] = None
    return RunOptions(**check_kwargs(RunOptions, _plain(values), ""))


def _plain(values: dict[str, Any]) -> dict[str, Any]:
    """Paths and numbers the command line gave as other scalar types, spelled as strings."""
    return {
        k: str(v) if k in ("ckpt", "init_weights") and v is not None else v
        for k, v in values.items()
    }


def check_added_keys(cfg: Any, overrides: Sequence[str]) -> None:
    """Refuse the keys ``overrides`` add with ``+``/``++`` that no config file defines.

    A new top-level key is refused unless the primary config has it; a new node under
    ``evaluators`` is refused when no evaluator file or experiment defines that key and the
    node names no plugin (so it would never run). Nested keys of a model, dataset, trainer
    or selected evaluator are left to their signature check.

    Raises:
        ConfigError: naming the override, the close names and the keys that exist.
    """
    added = {override: tuple(key.split(".")) for override, key in _added(overrides)}
    for override, parts in added.items():
        if parts[0] not in run_keys():
            fix = "Fix the spelling; an existing key is set without `+` (`seed=3`)."
            names = sorted(run_keys())
            close = difflib.get_close_matches(parts[0], names, n=3, cutoff=0.6)
            _refuse(override, parts[0], names, "a key of the run", fix, close)
        if parts[0] == "evaluators" and len(parts) > 1:
            _check_added_evaluator(cfg, override, ".".join(parts[1:3]), added.values())


@cache
def run_keys() -> frozenset[str]:
    """The top-level keys of the primary config ``robossl/conf/config.yaml``."""
    from importlib import resources

    from omegaconf import OmegaConf

    primary = OmegaConf.load(resources.files("robossl.conf") / "config.yaml")
    groups = {
        key
        for entry in primary.get("defaults", [])
        if OmegaConf.is_dict(entry)
        for key, option in entry.items()
        if option is not None
    }
    return frozenset({*primary.keys(), *groups} - {"defaults"})


def _added(overrides: Sequence[str]) -> list[tuple[str, str]]:
    """``(override text, key)`` of each ``+``/``++`` override of a value (not of a group)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from robossl.configs import groups

    known = groups()
    return [
        (o.input_line, o.key_or_group)
        for o in OverridesParser.create().parse_overrides(list(overrides))
        if (o.is_add() or o.is_force_add()) and o.package is None and o.key_or_group not in known
    ]


def _check_added_evaluator(
    cfg: Any, override: str, key: str, added: Iterable[tuple[str, ...]]
) -> None:
    """An evaluator node the command line alone made and that names no plugin is refused.

    ``key`` is ``<plugin>.<name>`` (or a bare ``<plugin>`` when the override stops there).
    """
    from omegaconf import OmegaConf

    from robossl.configs import evaluator_keys

    known = evaluator_keys()
    if key in known:
        return
    plugin, _, field = key.partition(".")
    named = OmegaConf.select(cfg, f"evaluators.{plugin}.name") if field == "name" else None
    if named is not None:  # the layout before evaluators were keyed by entry-point name
        raise ConfigError(
            f"`evaluators.{plugin}` (added by `{override}`) is an evaluator node one level too "
            f"high: evaluators are keyed by their entry-point name, so its options belong "
            f"under `evaluators.{named}` (`+evaluators.{named}.name={named}`)."
        )
    node = OmegaConf.select(cfg, f"evaluators.{key}") if "." in key else None
    path = ("evaluators", *key.split("."))
    from_command_line = {p[3] for p in added if p[:3] == path and len(p) > 3}
    if OmegaConf.is_dict(node) and ("name" in node or set(node) - from_command_line):
        return
    names = sorted((known | _evaluator_keys_in(cfg)) - {key})
    fix = (
        "Fix the spelling; to define a new evaluator on the command line, name its plugin "
        "too (`+evaluators.<plugin>.<name>.name=<plugin>.<name>`)."
    )
    what = "an evaluator of any config file or experiment, and names no plugin"
    close = [f"evaluators.{name}" for name in _close_evaluators(key, names)]
    _refuse(override, f"evaluators.{key}", names, what, fix, close)


def _evaluator_keys_in(cfg: Any) -> set[str]:
    """``<plugin>.<name>`` of the evaluator nodes of ``cfg`` (nodes in another layout are the
    run's to refuse, later, in their own words)."""
    from omegaconf import OmegaConf

    return {
        f"{plugin}.{name}"
        for plugin, group in (cfg.get("evaluators") or {}).items()
        if OmegaConf.is_dict(group) and "name" not in group
        for name in group
    }


def _close_evaluators(typed: str, names: Iterable[str]) -> list[str]:
    """Evaluators whose name is close to what was typed, with or without its plugin:
    ``acuracy`` and ``ggik.acuracy`` both find ``ggik.accuracy``."""
    first, _, rest = typed.partition(".")
    by_short = {name.split(".", 1)[-1]: name for name in names}
    if first in {name.split(".")[0] for name in names}:
        by_short = {s: n for s, n in by_short.items() if n.startswith(f"{first}.")}
        first = rest.split(".")[0]
    return [by_short[s] for s in difflib.get_close_matches(first, list(by_short), n=3, cutoff=0.6)]


def _refuse(
    override: str, key: str, names: list[str], what: str, fix: str, close: list[str]
) -> None:
    hint = f" Did you mean {' or '.join(f'`{c}`' for c in close)}?" if close else ""
    raise ConfigError(
        f"`{key}` (added by `{override}`) is not {what}, so the run would go on without it."
        f"{hint} The known names are: {', '.join(names)}. {fix}"
    )
