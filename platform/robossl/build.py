"""Building plugins from config nodes: ``{name: ..., **kwargs}`` plus injected arguments."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Any

from robossl import registry
from robossl.errors import ConfigError, PluginError
from robossl.sim import SimulatorSpec
from robossl.validation import check_kwargs

#: Constructor parameters the core fills in when a plugin asks for them by name.
INJECTABLE = ("simulator", "cache_dir", "seed")


def split_node(node: Any, where: str) -> tuple[str, dict[str, Any]]:
    """``(plugin name, plain kwargs)`` of a config node; errors name the config key."""
    from omegaconf import DictConfig, OmegaConf

    if isinstance(node, DictConfig):
        try:
            node = OmegaConf.to_container(node, resolve=True)
        except Exception as exc:
            raise ConfigError(f"Config node {where!r} could not be resolved: {exc}") from exc
    if not isinstance(node, Mapping) or "name" not in node:
        raise ConfigError(
            f"Config node {where!r} must be a mapping with a 'name:' key naming the plugin, "
            f"got {node!r}. Select one with an override such as `{where.split('.')[0]}=<option>`."
        )
    kwargs = dict(node)
    return str(kwargs.pop("name")), kwargs


def injected_kwargs(target: Callable, available: Mapping[str, Any]) -> dict[str, Any]:
    """The injectable values whose names appear in ``target``'s signature."""
    try:
        params = inspect.signature(target).parameters
    except (TypeError, ValueError):
        return {}
    return {k: v for k, v in available.items() if k in params and k in INJECTABLE}


def build(kind: str, node: Any, where: str, available: Mapping[str, Any]) -> Any:
    """Load the plugin named by ``node`` and construct it with its kwargs and injections.

    Raises:
        ConfigError: the plugin is unknown, broken, or raised while being built; the
            message names the config key, the plugin and its distribution.
    """
    name, kwargs = split_node(node, where)
    spec, target = _load(kind, name, where)
    clash = sorted(set(kwargs) & set(INJECTABLE) & set(injected_kwargs(target, available)))
    if clash:
        raise ConfigError(
            f"Config node {where!r} sets {clash}, which the core injects into {kind} {name!r}. "
            f"Remove those keys (set the top-level `seed` or `paths.cache_dir` instead)."
        )
    kwargs = check_kwargs(target, kwargs, where)
    kwargs.update(injected_kwargs(target, available))
    try:
        return target(**kwargs)
    except ConfigError as exc:  # the plugin's own check: its message, with the key
        raise ConfigError(f"`{where}` ({kind} {name!r}): {exc}") from exc
    except Exception as exc:
        raise ConfigError(
            f"Building {kind} {name!r} ({spec.distribution} {spec.version}, {spec.target}) from "
            f"config node {where!r} failed: {type(exc).__name__}: {exc}. Check the keys of "
            f"{where!r} (`robossl --cfg job` prints them)."
        ) from exc


def check_nodes(cfg: Any) -> None:
    """Check every plugin node's keys against its signature before anything is built.

    Building the simulator or dataset can take minutes (a PvP dataset collects its demos);
    a bad value of a later node (the model, an evaluator) is found first, in a second.
    """
    nodes = [(kind, cfg.get(kind), kind) for kind in ("simulator", "dataset", "model")]
    nodes += [
        ("evaluator", node, f"evaluators.{key}")
        for key, node in evaluator_nodes(cfg)
        if "name" in node
    ]
    for kind, node, where in nodes:
        if node is None:
            continue
        name, kwargs = split_node(node, where)
        _, target = _load(kind, name, where)
        check_kwargs(target, kwargs, where, injected=INJECTABLE)


def evaluator_nodes(cfg: Any) -> list[tuple[str, Any]]:
    """``(key, node)`` of every evaluator node, keyed by its entry-point name.

    Evaluators sit two levels down, ``evaluators.<plugin>.<name>``, so the key a user
    overrides (``evaluators.pvp.placing.num_rollouts=4``), the metric prefix
    (``eval/pvp.placing/...``) and the entry point are one name. A node there that names
    another plugin, or a plugin node at the first level (the layout before this one), is
    refused here, before anything is built.

    Raises:
        ConfigError: naming the node and where it belongs.
    """
    from omegaconf import OmegaConf

    found = []
    for plugin, group in (cfg.get("evaluators") or {}).items():
        if group is None:
            continue
        if not OmegaConf.is_dict(group) or "name" in group:
            name = group.get("name") if OmegaConf.is_dict(group) else None
            where = f"`evaluators.{name}`" if name else "`evaluators.<plugin>.<name>`"
            raise ConfigError(
                f"`evaluators.{plugin}` is an evaluator node one level too high: evaluators "
                f"are keyed by their entry-point name, so its options belong under {where}."
            )
        for short, node in group.items():
            key = f"{plugin}.{short}"
            if node is None:
                continue
            if not OmegaConf.is_dict(node):
                raise ConfigError(
                    f"`evaluators.{key}` must be a mapping of the evaluator's options, got "
                    f"{node!r}."
                )
            if "name" in node and node["name"] != key:
                raise ConfigError(
                    f"`evaluators.{key}` names the evaluator {node['name']!r}, but an evaluator "
                    f"is keyed by its entry-point name: set `evaluators.{key}.name={key}`, or "
                    f"move its options to `evaluators.{node['name']}`."
                )
            found.append((key, node))
    return found


def build_simulator(node: Any, cores: int = 1, where: str = "simulator") -> SimulatorSpec:
    """The :class:`~robossl.sim.SimulatorSpec` of a simulator node (its keys checked)."""
    name, kwargs = split_node(node, where)
    _, target = _load("simulator", name, where)
    return SimulatorSpec(target, check_kwargs(target, kwargs, where), where, cores)


def _load(kind: str, name: str, where: str) -> tuple[registry.PluginSpec, Any]:
    try:
        spec = registry.find(kind, name)
        return spec, registry.load_spec(spec)
    except PluginError as exc:
        raise ConfigError(f"Config node {where!r}: {exc}") from exc
