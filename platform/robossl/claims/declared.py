"""The claims each plugin declares: read from its package, checked, never imported as code.

A plugin names a package of its own in the entry-point group ``robossl.claims``; that package
holds ``claims.yaml`` (what the chapter claims and how we decide it) and ``records/`` (the
measurements ``robossl claims record`` extracted from runs)::

    [project.entry-points."robossl.claims"]
    ggik = "robossl_ggik.results"

``claims.yaml`` is a list under ``claims:``; each item has an ``id``, the ``figure`` or table,
the ``statement`` in a sentence, the ``dissertation``'s value as the dissertation reports it,
the ``command`` that measures it and the ``rule`` that decides it (:mod:`robossl.claims.rules`).
A claim about one model or setting names it under ``when`` (dotted keys of the run's composed
config and the values they must have), so that a baseline's run, which writes the same
metric keys, neither decides it nor is recorded as its measurement::

    when: {model.name: pvp.bc, model.head: gmm}
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from robossl.claims.rules import Rule, Untested
from robossl.errors import ConfigError

__all__ = ["CLAIMS_FILE", "Claim", "PluginClaims", "installed_claims", "load_claims"]

CLAIMS_FILE = "claims.yaml"


class Claim(BaseModel):
    """One claim of the dissertation, as a plugin tests it (or says why it cannot)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[a-z0-9][a-z0-9_]*$")
    figure: str
    statement: str
    dissertation: str
    command: str | None = None
    when: dict[str, str | int | float | bool] = Field(default_factory=dict)
    rule: Rule

    @model_validator(mode="after")
    def _command_unless_untested(self) -> Claim:
        if self.command is None and not isinstance(self.rule, Untested):
            raise ValueError("a tested claim needs the `command` that measures it")
        return self

    def applies_to(self, config: Mapping[str, Any]) -> bool:
        """Whether a run with this composed config measures the claim (its ``when`` holds)."""
        return all(_select(config, key) == value for key, value in self.when.items())

    def describe_when(self) -> str:
        """``when`` as ``key=value`` overrides, for messages."""
        return " ".join(f"{key}={value}" for key, value in self.when.items())


_MISSING = object()


def _select(config: Mapping[str, Any], dotted: str) -> Any:
    """The value at ``dotted`` in ``config`` (a DictConfig resolves it), or ``_MISSING``."""
    node: Any = config
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return _MISSING
        node = node[part]
    return node


class _ClaimsFile(BaseModel):
    model_config = ConfigDict(extra="forbid")
    claims: list[Claim]


@dataclass(frozen=True)
class PluginClaims:
    """A plugin's declared claims and the folder that holds them and their records."""

    plugin: str
    distribution: str
    folder: Path
    claims: tuple[Claim, ...]

    def qualified(self, claim: Claim) -> str:
        """``<plugin>.<id>``, the claim's name across plugins."""
        return f"{self.plugin}.{claim.id}"

    @property
    def records(self) -> Path:
        return self.folder / "records"


def load_claims(folder: Path, plugin: str, distribution: str = "?") -> PluginClaims:
    """Read and check ``folder/claims.yaml``.

    Raises:
        ConfigError: the file is missing, not YAML, or a claim breaks the schema (the
            message names the file, the claim and the field).
    """
    path = folder / CLAIMS_FILE
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"Claims of {plugin} ({path}) cannot be read: {exc}") from exc
    try:
        claims = _ClaimsFile.model_validate(raw).claims
    except ValidationError as exc:
        problems = "; ".join(
            f"{_where(raw, e['loc'])}: {e['msg']}" for e in exc.errors(include_url=False)
        )
        raise ConfigError(f"Claims of {plugin} ({path}) break the schema: {problems}") from None
    ids = [c.id for c in claims]
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise ConfigError(f"Claims of {plugin} ({path}) repeat ids: {', '.join(repeated)}")
    return PluginClaims(plugin, distribution, folder, tuple(claims))


def installed_claims() -> tuple[PluginClaims, ...]:
    """Every installed plugin's claims, by plugin name.

    Raises:
        ConfigError: a plugin's claims file is unreadable or breaks the schema.
    """
    from robossl import registry

    found = []
    for spec in registry.list_plugins("claims"):
        folder = Path(str(resources.files(spec.target)))
        found.append(load_claims(folder, spec.name, spec.distribution))
    return tuple(found)


def _where(raw: object, loc: tuple) -> str:
    """A pydantic error location as ``claims[3] (id 'x').rule.at_least``."""
    parts, node = [], raw
    for item in loc:
        if isinstance(item, int):
            parts[-1] += f"[{item}]"
            node = node[item] if isinstance(node, list) and item < len(node) else None
            if isinstance(node, dict) and "id" in node and len(parts) == 1:
                parts[-1] += f" (id {node['id']!r})"
        else:
            parts.append(str(item))
            node = node.get(item) if isinstance(node, dict) else None
    return ".".join(parts) or "the file"
