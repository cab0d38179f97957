"""Plugin discovery through entry points: explicit, lazy and isolated.

Listing reads entry-point metadata and locates source files without importing
them, so ``robossl plugins list`` stays fast and a broken plugin cannot break
the listing. ``load`` imports one plugin on first use and checks it against
the contract of its kind.

A distribution that requires ``robossl`` but declares none of its entry points is a
*library* (``robossl-robots``): code that plugins import, nothing the runner builds.
:func:`list_libraries` finds those from the same metadata, so a library is listed
rather than missing, and a plugin whose entry-point group is misspelt shows up as one.
"""

from __future__ import annotations

import ast
import difflib
import importlib.util
import re
from dataclasses import dataclass, field
from functools import cache
from importlib import metadata
from pathlib import Path

from robossl.errors import PluginLoadError, PluginNotFoundError, PluginValidationError

#: kind -> entry-point group. These names are public API.
GROUPS: dict[str, str] = {
    "model": "robossl.models",
    "dataset": "robossl.datasets",
    "simulator": "robossl.simulators",
    "evaluator": "robossl.evaluators",
    "config": "robossl.configs",
    "command": "robossl.commands",
    "claims": "robossl.claims",
}


@dataclass(frozen=True)
class PluginSpec:
    """One entry point as listed: who provides it and where it points."""

    kind: str
    name: str
    distribution: str
    version: str
    target: str
    entry_point: metadata.EntryPoint = field(repr=False, compare=False)

    @property
    def qualified_name(self) -> str:
        """``dist:name``, the spelling that picks one of several same-named plugins."""
        return f"{self.distribution}:{self.name}"


def _check_kind(kind: str) -> str:
    if kind not in GROUPS:
        raise PluginNotFoundError(
            f"Unknown plugin kind {kind!r}. Kinds are: {', '.join(GROUPS)}.", kind=kind, name=""
        )
    return GROUPS[kind]


@cache
def _all_specs() -> tuple[PluginSpec, ...]:
    """Every robossl entry point of every installed distribution, deduplicated."""
    kind_of_group = {group: kind for kind, group in GROUPS.items()}
    seen: dict[tuple[str, str, str], PluginSpec] = {}
    for dist in metadata.distributions():
        dist_name = dist.metadata["Name"] or "?"
        for ep in dist.entry_points:
            kind = kind_of_group.get(ep.group)
            if kind is None:
                continue
            key = (kind, ep.name, dist_name)
            seen.setdefault(
                key, PluginSpec(kind, ep.name, dist_name, dist.version or "?", ep.value, ep)
            )
    return tuple(sorted(seen.values(), key=lambda s: (s.kind, s.name, s.distribution)))


#: Kinds whose entry points are named ``<plugin>.<name>``; a plugin has one config package
#: and one command, named after the plugin itself.
NAMESPACED_KINDS = ("model", "dataset", "simulator", "evaluator")


def plugin_prefix(distribution: str) -> str:
    """The name a distribution's plugins start with: ``robossl-ssm`` -> ``ssm``."""
    name = distribution.lower().replace("_", "-")
    return name.removeprefix("robossl-").replace("-", "_")


def naming_problem(spec: PluginSpec) -> str | None:
    """Why ``spec``'s name breaks the ``<plugin>.<name>`` rule, or None when it keeps it."""
    prefix = plugin_prefix(spec.distribution)
    if spec.kind not in NAMESPACED_KINDS or spec.name.startswith(f"{prefix}."):
        return None
    return (
        f"{spec.kind} {spec.name!r} of {spec.distribution}: entry points are named "
        f"'{prefix}.<name>' (e.g. '{prefix}.{spec.name.rpartition('.')[2]}')"
    )


@dataclass(frozen=True)
class LibrarySpec:
    """A library distribution as listed: its import packages and its metadata."""

    distribution: str
    version: str
    summary: str
    packages: tuple[str, ...]


@cache
def list_libraries() -> tuple[LibrarySpec, ...]:
    """Installed distributions that require robossl and declare no robossl entry point."""
    groups = set(GROUPS.values())
    found: dict[str, LibrarySpec] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"] or "?"
        if name in found or not _requires_robossl(dist.requires or []):
            continue
        if any(ep.group in groups for ep in dist.entry_points):
            continue
        top_level = (dist.read_text("top_level.txt") or "").split()
        packages = tuple(top_level) or (re.sub(r"[-.]+", "_", name).lower(),)
        summary = dist.metadata["Summary"] or ""
        found[name] = LibrarySpec(name, dist.version or "?", summary, packages)
    return tuple(sorted(found.values(), key=lambda s: s.distribution))


def _requires_robossl(requirements: list[str]) -> bool:
    """Whether a ``Requires-Dist`` list names the core unconditionally (no extra)."""
    for requirement in requirements:
        spec, _, marker = requirement.partition(";")
        project = re.split(r"[\s\[<>=!~(]", spec.strip(), maxsplit=1)[0]
        if project.lower() == "robossl" and "extra" not in marker:
            return True
    return False


def clear_cache() -> None:
    """Forget the discovered entry points (after installing a plugin in-process)."""
    _all_specs.cache_clear()
    list_libraries.cache_clear()


def list_plugins(kind: str | None = None) -> list[PluginSpec]:
    """All installed plugins, sorted by kind and name; ``kind`` filters."""
    if kind is not None:
        _check_kind(kind)
    return [s for s in _all_specs() if kind is None or s.kind == kind]


def config_packages() -> list[tuple[str, str]]:
    """``(distribution, package)`` of every ``robossl.configs`` entry point."""
    return [(s.distribution, s.target) for s in list_plugins("config")]


def find(kind: str, name: str) -> PluginSpec:
    """The one plugin of ``kind`` called ``name`` (or ``dist:name``).

    Raises:
        PluginNotFoundError: no such name; the message suggests close names.
        PluginValidationError: two distributions provide the name.
    """
    group = _check_kind(kind)
    dist, _, short = name.rpartition(":")
    candidates = [s for s in list_plugins(kind) if s.name == short]
    if dist:
        candidates = [s for s in candidates if s.distribution == dist]
    if not candidates:
        raise PluginNotFoundError(_not_found_message(kind, group, name), kind=kind, name=name)
    if len(candidates) > 1:
        holders = " and ".join(f"{s.distribution} {s.version} ({s.target})" for s in candidates)
        choices = ", ".join(repr(s.qualified_name) for s in candidates)
        raise PluginValidationError(
            f"The {kind} name {short!r} is provided by {holders}. "
            f"Pick one by writing {choices}, or uninstall one of them.",
            kind=kind,
            name=short,
            distribution=candidates[0].distribution,
        )
    return candidates[0]


def _not_found_message(kind: str, group: str, name: str) -> str:
    names = sorted({s.name for s in list_plugins(kind)})
    close = difflib.get_close_matches(name.rpartition(":")[2], names, n=3, cutoff=0.5)
    hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    available = ", ".join(names) if names else "none installed"
    return (
        f"No {kind} plugin named {name!r} (entry-point group {group!r}).{hint} "
        f"Available {kind}s: {available}. `robossl plugins list` shows every plugin."
    )


def load(kind: str, name: str) -> object:
    """Import the plugin and check it against the contract of its kind."""
    spec = find(kind, name)
    return load_spec(spec)


def load_spec(spec: PluginSpec) -> object:
    """Import one listed plugin and validate it; errors name plugin and distribution."""
    try:
        obj = spec.entry_point.load()
    except Exception as exc:
        raise PluginLoadError(
            f"The {spec.kind} plugin {spec.name!r} from {spec.distribution} {spec.version} "
            f"failed to import ({spec.target}): {type(exc).__name__}: {exc}. Reinstall or fix that "
            f"distribution; other plugins are unaffected.",
            kind=spec.kind,
            name=spec.name,
            distribution=spec.distribution,
        ) from exc
    problem = _contract_problem(spec.kind, obj)
    if problem:
        raise PluginValidationError(
            f"The {spec.kind} plugin {spec.name!r} from {spec.distribution} points to "
            f"{spec.target}, which {problem}.",
            kind=spec.kind,
            name=spec.name,
            distribution=spec.distribution,
        )
    return obj


def _contract_problem(kind: str, obj: object) -> str | None:
    """Why ``obj`` does not fit ``kind``, or None when it does."""
    if kind == "model":
        import lightning

        if not (isinstance(obj, type) and issubclass(obj, lightning.LightningModule)):
            return f"is {_describe(obj)}, not a lightning.LightningModule subclass"
    elif kind == "dataset":
        import lightning

        if not (isinstance(obj, type) and issubclass(obj, lightning.LightningDataModule)):
            return f"is {_describe(obj)}, not a lightning.LightningDataModule subclass"
    elif kind == "simulator":
        if not callable(obj):
            return f"is {_describe(obj)}, not a callable returning a dm_env.Environment"
    elif kind == "evaluator":
        if not isinstance(obj, type) or not any("__call__" in vars(c) for c in obj.__mro__[:-1]):
            return f"is {_describe(obj)}, not a class whose instances are called as evaluator(ctx)"
        from robossl.needs import Needs

        if not isinstance(getattr(obj, "needs", None), Needs):
            return (
                f"is {_describe(obj)} without a `needs = robossl.evaluation.Needs(...)` class "
                "attribute saying which parts of a run (model, dataset, simulator) it reads"
            )
    elif kind == "config" and not hasattr(obj, "__path__"):
        return f"is {_describe(obj)}, not a package of config groups"
    elif kind == "command" and not callable(getattr(obj, "main", None)):
        return f"is {_describe(obj)}, not a module with a main(argv) function"
    elif kind == "claims":
        return _claims_problem(obj)
    return None


def _claims_problem(obj: object) -> str | None:
    """Why ``obj`` is not a package holding a valid ``claims.yaml``, or None."""
    if not hasattr(obj, "__path__"):
        return f"is {_describe(obj)}, not a package holding claims.yaml"
    from robossl.claims.declared import load_claims
    from robossl.errors import ConfigError

    try:
        load_claims(Path(list(obj.__path__)[0]), obj.__name__)
    except ConfigError as exc:
        return f"holds claims that cannot be used: {exc}"
    return None


def _describe(obj: object) -> str:
    if isinstance(obj, type):
        return f"the class {obj.__module__}.{obj.__qualname__}"
    return f"a {type(obj).__name__}"


def inspect_spec(spec: PluginSpec) -> tuple[str, str, str]:
    """``(status, summary, error)`` from source files alone, importing nothing.

    status is ``found`` when the target's source and attribute exist, ``broken``
    otherwise (module missing, attribute missing, syntax error).
    """
    module, _, attr = spec.target.partition(":")
    try:
        path = _module_source(module)
    except (ImportError, ValueError) as exc:
        return "broken", "", f"module {module!r} not found: {exc}"
    if path is None:
        return "found", "", ""
    if spec.kind in ("config", "command") or not attr:
        return "found", _docstring_line(path, None), ""
    try:
        summary = _docstring_line(path, attr.split(".")[0])
    except SyntaxError as exc:
        return "broken", "", f"syntax error in {path}: {exc}"
    except LookupError:
        return "broken", "", f"{module} defines no {attr!r}"
    return "found", summary, ""


def _module_source(module: str) -> Path | None:
    """Source file of ``module`` located without executing any package ``__init__``."""
    top, *rest = module.split(".")
    spec = importlib.util.find_spec(top)
    if spec is None:
        raise ImportError(f"no top-level package {top!r}")
    if not rest:
        return Path(spec.origin) if spec.origin and spec.origin.endswith(".py") else None
    bases = [Path(p) for p in spec.submodule_search_locations or []]
    for base in bases:
        candidate = base.joinpath(*rest)
        for path in (candidate.with_suffix(".py"), candidate / "__init__.py"):
            if path.is_file():
                return path
    raise ImportError(f"no submodule {'.'.join(rest)!r} in {top}")


def locate_package(package: str) -> Path | None:
    """The folder of a package, found without executing any ``__init__``; None if absent."""
    try:
        source = _module_source(package)
    except (ImportError, ValueError):
        return None
    return source.parent if source is not None and source.name == "__init__.py" else None


def _docstring_line(path: Path, name: str | None) -> str:
    """First docstring line of ``name`` in the file (or of the module when None)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    node: ast.AST | None = tree
    if name is not None:
        node = next(
            (
                n
                for n in tree.body
                if isinstance(n, ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
                and n.name == name
            ),
            None,
        )
        if node is None:
            if any(_assigns(n, name) for n in tree.body):
                return ""
            raise LookupError(name)
    doc = ast.get_docstring(node) or ""  # type: ignore[arg-type]
    return doc.strip().splitlines()[0] if doc.strip() else ""


def _assigns(node: ast.stmt, name: str) -> bool:
    """Whether a top-level statement binds ``name`` (assignment or import)."""
    if isinstance(node, ast.Assign):
        return any(isinstance(t, ast.Name) and t.id == name for t in node.targets)
    if isinstance(node, ast.ImportFrom | ast.Import):
        return any((a.asname or a.name.split(".")[-1]) == name for a in node.names)
    return False
