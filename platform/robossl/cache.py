"""The dataset cache: generated data built once, shared by every job that asks for it.

A plugin calls :func:`get_or_build` with the config that determines its data and a
version string it bumps when the generating code changes. The entry is the folder
``cache_dir/<name>-<hash>``, where the hash covers a canonical JSON of
``(config, version)``. ``build(folder)`` writes into a temporary sibling folder; the
core then writes ``manifest.json`` (config, version, size and sha256 of every file)
and renames the folder into place, all while holding a per-entry file lock. So
parallel sweep jobs generate once, never see a half-written entry, and an entry
whose files no longer match the manifest is regenerated.

Every call checks every file of the entry by content (its sha256), not only by size: a
block of zeros written into a file keeps its size, and data used damaged changes results
without a word. docs/cache.md gives the cost on the largest entry an experiment writes.

Entries are read-only once built: a file added, removed or changed afterwards makes
the entry count as corrupt. Progress bars during a long build are the plugin's own.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
import shutil
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from filelock import FileLock, Timeout

from robossl.errors import ConfigError

__all__ = ["MANIFEST", "cache_key", "get_or_build"]

MANIFEST = "manifest.json"
"""File name of the manifest inside every entry (a build must not write it)."""

_FORMAT = 1
_HASH_CHARS = 16
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*")
_TMP = ".tmp-"
_log = logging.getLogger(__name__)


def get_or_build(
    cache_dir: str | os.PathLike[str],
    name: str,
    config: Mapping[str, Any],
    version: str,
    build: Callable[[Path], None],
) -> Path:
    """Return the entry folder for ``(config, version)``, building it first if needed.

    Args:
        cache_dir: the cache root (``paths.cache_dir``); created when missing.
        name: a readable prefix of the entry folder, e.g. ``"ggik-problems"``; letters,
            digits and ``. _ + -`` only, so it can never point outside ``cache_dir``.
        config: everything that determines the data (plain JSON values or an omegaconf
            container); equal configs share an entry whatever their key order.
        version: the plugin's data-format version; bump it when the generator changes.
        build: called as ``build(folder)`` with an empty temporary folder to fill. It
            runs at most once per entry across processes; if it raises, nothing is
            kept and the exception propagates.

    Returns:
        The entry folder, holding exactly what ``build`` wrote plus ``manifest.json``.

    Raises:
        ConfigError: ``name``, ``config``, ``version`` or ``cache_dir`` is unusable; the
            message says which and why.
    """
    _check_name(name)
    key = cache_key(config, version)
    root = _make_root(cache_dir)
    entry = root / f"{name}-{key[:_HASH_CHARS]}"
    with _locked(root / f"{entry.name}.lock", entry):
        _remove_temp_folders(entry)
        problem = _check_entry(entry, key)
        if problem is None:
            return entry
        if problem != "missing":
            _discard(entry, problem)
        _build_entry(entry, key, _plain(config, "config"), version, build)
    return entry


def cache_key(config: Mapping[str, Any], version: str) -> str:
    """The full sha256 hex digest naming the entry of ``(config, version)``.

    Raises:
        ConfigError: ``config`` holds values JSON cannot represent exactly, or
            ``version`` is not a non-empty string.
    """
    if not isinstance(version, str) or not version:
        raise ConfigError(f"cache version must be a non-empty string, got {version!r}")
    if not isinstance(config, Mapping):
        raise ConfigError(f"cache config must be a mapping, got {type(config).__name__}")
    payload = {"config": _plain(config, "config"), "version": version}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(value: Any, where: str) -> Any:
    """``value`` as plain JSON types, or a ConfigError naming the offending key path."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"cache config value {where} = {value!r} is not a finite number")
        return value
    if type(value).__module__ == "numpy" and hasattr(value, "item"):
        return _plain(value.item(), where)  # numpy scalars: hash like the Python number
    if isinstance(value, Mapping):
        return {_plain_key(k, where): _plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, Sequence) and not isinstance(value, bytes | bytearray):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise ConfigError(
        f"cache config value {where} is a {type(value).__name__} ({value!r}), which JSON "
        "cannot represent; pass plain numbers, strings, booleans, lists and mappings"
    )


def _plain_key(key: Any, where: str) -> str:
    if not isinstance(key, str):
        raise ConfigError(f"cache config key {key!r} under {where} must be a string")
    return key


def _check_name(name: Any) -> None:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(
            f"cache entry name {name!r} is invalid: use letters, digits and '._+-' only, "
            "starting with a letter or digit (no path separators)"
        )


def _make_root(cache_dir: str | os.PathLike[str]) -> Path:
    root = Path(cache_dir)
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(
            f"cache_dir {str(root)!r} cannot be used as a folder ({err.strerror}); "
            "set paths.cache_dir (or ROBOSSL_CACHE) to a writable folder"
        ) from err
    return root


class _locked:
    """The entry's file lock; says so in the log when another process holds it."""

    def __init__(self, lock_path: Path, entry: Path):
        self._lock = FileLock(str(lock_path))
        self._entry = entry

    def __enter__(self) -> None:
        try:
            self._lock.acquire(timeout=0)
        except Timeout:
            _log.info("waiting for another process building cache entry %s", self._entry)
            self._lock.acquire()

    def __exit__(self, *exc: object) -> None:
        self._lock.release()


def _check_entry(entry: Path, key: str) -> str | None:
    """Why ``entry`` cannot be used as is, or None when every file matches its manifest."""
    if not entry.exists() and not entry.is_symlink():
        return "missing"
    if not entry.is_dir():
        return "not a folder"
    try:
        manifest = json.loads((entry / MANIFEST).read_text(encoding="utf-8"))
        files = {
            rel: {"size": int(f["size"]), "sha256": str(f["sha256"])}
            for rel, f in manifest["files"].items()
        }
        if manifest.get("key") != key or manifest.get("format") != _FORMAT:
            return "manifest belongs to another config"
    except (OSError, ValueError, KeyError, TypeError):
        return "manifest missing or unreadable"
    differ = set(_list_files(entry)) ^ set(files)
    if differ:
        return f"files missing or added: {', '.join(sorted(differ)[:3])}"
    for rel, want in files.items():
        path = entry / rel
        if path.stat().st_size != want["size"]:
            return f"{rel} has the wrong size"
        if _sha256(path) != want["sha256"]:
            return f"{rel} fails its sha256 check"
    return None


def _remove_temp_folders(entry: Path) -> None:
    """Delete what killed builds left behind; safe because we hold the entry's lock."""
    for stale in entry.parent.glob(f".{entry.name}{_TMP}*"):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


def _discard(entry: Path, problem: str) -> None:
    """Move a corrupt entry aside in one rename (it is whole or gone), then delete it."""
    _log.warning("cache entry %s is unusable (%s); regenerating it", entry, problem)
    trash = entry.with_name(f".{entry.name}{_TMP}corrupt-{uuid.uuid4().hex}")
    entry.rename(trash)
    _remove_temp_folders(entry)


def _build_entry(
    entry: Path, key: str, config: Any, version: str, build: Callable[[Path], None]
) -> None:
    """Run ``build`` in a temporary sibling, write the manifest, rename into place."""
    tmp = entry.with_name(f".{entry.name}{_TMP}{os.getpid()}-{uuid.uuid4().hex}")
    tmp.mkdir()
    try:
        build(tmp)
        if (tmp / MANIFEST).exists():
            raise ValueError(f"the cache build for {entry.name} wrote {MANIFEST}, a reserved name")
        files = {rel: _describe(tmp / rel) for rel in _list_files(tmp)}
        manifest = {"format": _FORMAT, "key": key, "version": version, "config": config}
        text = json.dumps({**manifest, "files": files}, indent=2, sort_keys=True)
        (tmp / MANIFEST).write_text(text + "\n", encoding="utf-8")
        tmp.rename(entry)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _list_files(folder: Path) -> list[str]:
    """Every file under ``folder`` except the manifest, as sorted POSIX relative paths."""
    found = (p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    return sorted(rel for rel in found if rel != MANIFEST)


def _describe(path: Path) -> dict[str, Any]:
    return {"size": path.stat().st_size, "sha256": _sha256(path)}


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()
