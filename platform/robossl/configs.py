"""The config files every installed plugin ships, and the names two of them would shadow.

Hydra takes the first match of ``<group>/<option>.yaml`` on its search path, so two
plugins shipping the same path would silently hide one of them. This module lists every
config package's files (from the file system, importing nothing), reports the paths
provided twice, checks that each plugin's options are namespaced by its name
(``evaluators/ggik_accuracy.yaml``, ``experiment/ggik/quick.yaml``), and answers which
options a group has, for the close-name suggestions of a misspelt selection.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from robossl import registry
from robossl.errors import ConfigError

__all__ = [
    "ConfigSource",
    "check_choices",
    "check_option",
    "collisions",
    "evaluator_key_problems",
    "evaluator_keys",
    "group_options",
    "namespace_problems",
    "sources",
]

#: Groups of the core itself; everything else under a plugin's package is a plugin group.
CORE_PROVIDER = "robossl (core)"


@dataclass(frozen=True)
class ConfigSource:
    """One config package on Hydra's search path.

    Attributes:
        provider: the distribution shipping it (``robossl (core)`` for the core's own).
        namespace: the plugin's config entry-point name (``ggik``); "" for the core.
        package: the importable package (``robossl_ggik.conf``).
        files: config paths relative to the package, ``group/option.yaml`` style.
    """

    provider: str
    namespace: str
    package: str
    files: tuple[str, ...]


def sources() -> tuple[ConfigSource, ...]:
    """The core's config package and every ``robossl.configs`` entry point's, in search order."""
    found = [ConfigSource(CORE_PROVIDER, "", "robossl.conf", _yaml_files("robossl.conf"))]
    for spec in registry.list_plugins("config"):
        files = _yaml_files(spec.target) if registry.inspect_spec(spec)[0] != "broken" else ()
        found.append(ConfigSource(spec.distribution, spec.name, spec.target, files))
    return tuple(found)


@cache
def _yaml_files(package: str) -> tuple[str, ...]:
    folder = registry.locate_package(package)
    if folder is None:
        return ()
    return tuple(sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.yaml")))


def collisions() -> dict[str, list[str]]:
    """Config paths shipped by more than one provider -> the providers, in search order."""
    providers: dict[str, list[str]] = {}
    for source in sources():
        for path in source.files:
            providers.setdefault(path, []).append(source.provider)
    return {path: names for path, names in providers.items() if len(names) > 1}


def namespace_problems() -> dict[str, list[str]]:
    """Per plugin provider, its option files not namespaced by its config entry-point name."""
    problems: dict[str, list[str]] = {}
    for source in sources()[1:]:
        bad = [f for f in source.files if not _namespaced(f, source.namespace)]
        if bad:
            problems[source.provider] = bad
    return problems


def _namespaced(path: str, namespace: str) -> bool:
    """``group/<ns>.yaml``, ``group/<ns>_x.yaml`` or ``group/<ns>/...`` are namespaced."""
    parts = Path(path).parts
    if len(parts) < 2:
        return True  # a file at the package root is no option of any group
    first = Path(parts[1]).stem if len(parts) == 2 else parts[1]
    return first == namespace or first.startswith(f"{namespace}_")


def evaluator_key_problems() -> list[str]:
    """One line per evaluator option file whose key is not the entry-point name it names."""
    import yaml

    lines = []
    for source in sources()[1:]:
        folder = registry.locate_package(source.package)
        for rel in source.files if folder is not None else ():
            if not rel.startswith("evaluators/"):
                continue
            try:
                content = yaml.safe_load((folder / rel).read_text(encoding="utf-8")) or {}
            except (OSError, yaml.YAMLError):
                continue  # unreadable files are the composition check's to report
            for plugin, group in content.items() if isinstance(content, dict) else ():
                nodes = group.items() if isinstance(group, dict) and "name" not in group else []
                if not nodes and plugin != "defaults":
                    lines.append(
                        f"{source.provider}: {rel} keys an evaluator `{plugin}` at the "
                        "first level; use `<plugin>: {<name>: {name: <plugin>.<name>}}`"
                    )
                for short, node in nodes:
                    named = node.get("name") if isinstance(node, dict) else None
                    if named is not None and named != f"{plugin}.{short}":
                        lines.append(
                            f"{source.provider}: {rel} keys `{plugin}.{short}` but names the "
                            f"evaluator `{named}`; the key must be its entry-point name"
                        )
    return lines


def group_options(group: str) -> list[str]:
    """The options of a config group across every source (``ggik/quick`` for nested files)."""
    prefix = group.rstrip("/") + "/"
    return sorted(
        {
            f[len(prefix) : -len(".yaml")]
            for source in sources()
            for f in source.files
            if f.startswith(prefix)
        }
    )


def evaluator_keys() -> set[str]:
    """The evaluator keys the option files define (``ggik.accuracy`` for the file
    ``evaluators/ggik_accuracy.yaml``), read from the files without composing anything."""
    keys: set[str] = set()
    for source in sources():
        folder = registry.locate_package(source.package)
        for rel in source.files if folder is not None else ():
            if rel.startswith("evaluators/"):
                keys |= _two_level_keys(folder / rel)
    return keys


@cache
def _two_level_keys(path: Path) -> frozenset[str]:
    import yaml

    try:
        content = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return frozenset()
    if not isinstance(content, dict):
        return frozenset()
    return frozenset(
        f"{plugin}.{name}"
        for plugin, group in content.items()
        if plugin != "defaults" and isinstance(group, dict)
        for name in group
    )


def groups() -> set[str]:
    """Every top-level config group some source ships."""
    return {f.split("/", 1)[0] for source in sources() for f in source.files if "/" in f}


def check_option(group: str, option: str) -> None:
    """Raise when ``group=option`` names no config file, or one two providers ship.

    Raises:
        ConfigError: the option does not exist (with close names), or is shadowed.
    """
    options = group_options(group)
    if option not in options:
        close = difflib.get_close_matches(option, options, n=3, cutoff=0.5)
        hint = f" Did you mean {' or '.join(f'`{group}={c}`' for c in close)}?" if close else ""
        hint += _missing_plugin(option, bool(close))
        raise ConfigError(
            f"`{group}={option}`: there is no option {option!r} in config group {group!r}.{hint} "
            f"Its options are: {', '.join(options) or '(none)'}. `robossl --help` lists every "
            f"group; a plugin's options appear once it is installed."
        )
    shadowed = collisions().get(f"{group}/{option}.yaml")
    if shadowed:
        raise ConfigError(shadow_message(f"{group}/{option}.yaml", shadowed))


def _missing_plugin(option: str, has_close: bool) -> str:
    """A sentence for an option namespaced by a plugin that is not installed."""
    namespace = option.split("/")[0].split("_")[0]
    if namespace in {source.namespace for source in sources()}:
        return ""
    if namespace == "example":
        return (
            " The example plugin is not installed: `make demo` scaffolds and installs it, or "
            "`robossl new-plugin example --dir build/demo && .venv/bin/pip install -e "
            "build/demo/example`."
        )
    if has_close:
        return ""
    return (
        f" No installed plugin has the namespace {namespace!r} (`robossl plugins list` shows "
        f"what is installed)."
    )


def shadow_message(path: str, providers: list[str]) -> str:
    """The one-paragraph error for a config path shipped by several providers."""
    return (
        f"The config file {path} is shipped by {' and '.join(providers)}; Hydra would silently "
        f"use the first ({providers[0]}) and hide the other. Uninstall one of them, or rename "
        f"the option in one plugin (options are namespaced by plugin: <group>/<plugin>_<name>)."
    )


def check_choices(choices: Mapping[str, object]) -> None:
    """Raise when any group choice of a composed run (``hydra.runtime.choices``) is shadowed."""
    clashes = collisions()
    for group, choice in choices.items():
        if group.startswith("hydra") or choice in (None, "null"):
            continue
        for option in _as_options(choice):
            path = f"{group}/{option}.yaml"
            if path in clashes:
                raise ConfigError(shadow_message(path, clashes[path]))


def _as_options(choice: object) -> Iterable[str]:
    if isinstance(choice, list | tuple):
        return [str(c) for c in choice]
    text = str(choice)
    if text.startswith("[") and text.endswith("]"):
        return [c.strip() for c in text[1:-1].split(",") if c.strip()]
    return [text]
