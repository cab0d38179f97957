"""The project's paragraph for an override Hydra could not apply to the composed config.

Hydra answers a misspelt nested key (``trainer.max_epoch=5``) with "Could not override ...
To append to your config use +trainer.max_epoch=5", which advises adding the typo as a new
key. Here the same failure names the close keys the node has (its config keys and, for a
plugin or the Trainer, the arguments its signature takes), or says that the run selects no
such node at all (``simulator.image_size=...`` in a run without a simulator).
"""

from __future__ import annotations

import difflib
import inspect
import re
from collections.abc import Sequence
from typing import Any

__all__ = ["explain_composition"]

_FAILED_KEY = re.compile(r"Could not override '([^']+)'")

#: Top-level nodes built from a registry kind, by their ``name`` key.
_KINDS = {"simulator": "simulator", "dataset": "dataset", "model": "model"}


def explain_composition(message: str, args: Sequence[str]) -> str | None:
    """The paragraph for Hydra's composition error ``message``; None when it is another one."""
    match = _FAILED_KEY.search(message)
    if match is None:
        return None
    key = match.group(1)
    override = next((a for a in args if a.lstrip("+~").partition("=")[0] == key), key)
    others = [a for a in args if a != override and "=" in a and not a.startswith("-")]
    cfg = _compose(others)
    if cfg is None:
        return (
            f"`{override}`: the composed config has no key `{key}`. Check its spelling "
            f"(`robossl --cfg job {' '.join(others)}` prints the keys the run has)."
        )
    parts = key.split(".")
    parent, depth = _deepest_node(cfg, parts)
    choices = " ".join(a for a in others if a.partition("=")[0] == "experiment")
    if parent is None:
        return _no_such_node(override, ".".join(parts[: depth + 1]), choices)
    where, missing = ".".join(parts[:depth]), parts[depth]
    own = sorted(map(str, parent.keys()))
    accepted = _signature_names(where, parent)
    close = difflib.get_close_matches(missing, sorted({*own, *accepted}), n=3, cutoff=0.6)
    prefix = f"{where}." if where else ""
    hint = f" Did you mean {' or '.join(f'`{prefix}{c}`' for c in close)}?" if close else ""
    owner = f"`{where}`" if where else "the run"
    if missing in accepted:
        return (
            f"`{override}`: `{key}` is an argument {owner} accepts that no config sets, so "
            f"Hydra refuses to override it. Add it instead: `+{override}`."
        )
    more = " (and the other arguments it accepts)" if accepted else ""
    return (
        f"`{override}`: {owner} has no key `{missing}`.{hint} Its keys are: "
        f"{', '.join(own) or '(none)'}{more}. Fix the spelling; `robossl --cfg job "
        f"{' '.join(others)}` prints the whole config."
    )


def _no_such_node(override: str, where: str, choices: str) -> str:
    top = where.split(".")[0]
    run = f"`{choices}`" if choices else "this run"
    if top in _KINDS:
        from robossl.configs import group_options

        options = ", ".join(group_options(top)) or "(none installed)"
        return (
            f"`{override}`: {run} selects no {top} (`{top}` is null), so there is no "
            f"`{where}` to set. Select one with `{top}=<option>` (its options: {options}), or "
            f"drop the override."
        )
    return (
        f"`{override}`: {run} has no `{where}` (it is null or not a config node), so its keys "
        f"cannot be set. Drop the override, or select the config that defines `{where}`."
    )


def _compose(overrides: list[str]) -> Any:
    """The config composed from ``overrides`` (sweeps read as their first value); None if not."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    for attempt in (overrides, [o for o in overrides if o.startswith("experiment=")], []):
        GlobalHydra.instance().clear()
        try:
            with initialize_config_module("robossl.conf", version_base="1.3"):
                return compose("config", overrides=[_first_value(o) for o in attempt])
        except Exception:
            continue
        finally:
            GlobalHydra.instance().clear()
    return None


def _first_value(override: str) -> str:
    key, _, value = override.partition("=")
    return f"{key}={value.split(',')[0]}" if "," in value and "[" not in value else override


def _deepest_node(cfg: Any, parts: list[str]) -> tuple[Any, int]:
    """``(node, depth)``: the config node at ``parts[:depth]``, the deepest one that exists.

    The node is None when ``parts[:depth + 1]`` is there but null (nothing selected).
    """
    from omegaconf import DictConfig

    node: Any = cfg
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if not isinstance(child, DictConfig):
            return (None if part in node and child is None else node), depth
        node = child
    return node, len(parts) - 1


def _signature_names(where: str, node: Any) -> list[str]:
    """The arguments the object a node builds accepts (empty when it cannot be told)."""
    target = _target(where, node)
    if target is None:
        return []
    try:
        params = inspect.signature(target).parameters.values()
    except (TypeError, ValueError):
        return []
    variadic = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    return [p.name for p in params if p.kind not in variadic and p.name != "self"]


def _target(where: str, node: Any) -> Any:
    try:
        if "_target_" in node:
            from hydra.utils import get_class

            return get_class(str(node["_target_"]))
        if "name" not in node:
            return None
        from robossl import registry

        parts = where.split(".")
        kind = "evaluator" if parts[0] == "evaluators" and len(parts) == 3 else _KINDS.get(where)
        return None if kind is None else registry.load(kind, str(node["name"]))
    except Exception:
        return None
