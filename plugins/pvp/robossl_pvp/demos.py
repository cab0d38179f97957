"""Placing demonstrations in robomimic's HDF5 layout, committed one episode at a time.

Layout (what robomimic's ``SequenceDataset`` reads)::

    data                      attrs: total (samples), env_args (JSON), failures (JSON)
    data/demo_N               attrs: num_samples, plus what the collector adds (seed, target)
    data/demo_N/obs/<key>     (T, ...) per observation key, e.g. wrist_rgb (T, S, S, 3) uint8
    data/demo_N/actions       (T, 7) float32
    data/demo_N/rewards       (T,) float32
    data/demo_N/dones         (T,) uint8
    mask/train, mask/valid    demo names (bytes)

Collection runs for hours on a real robot and for minutes here, and a worker can be killed
at any time, so the writer never holds the file open between episodes: each commit opens
the file, writes the episode under a hidden name, renames it to ``demo_N`` (one link
operation), rewrites the masks and counts, and closes the file. A SIGKILL therefore loses
at most the episode being written; the hidden group it leaves is dropped by the next
writer, and a rerun continues at the next index. The file is written with HDF5's default
(earliest) format on purpose: the newer format marks files open for writing in the
superblock, and a killed writer would leave a file no reader opens without ``h5clear``.

The train/valid split of demo ``i`` depends on ``i`` alone (demo 0, then every
``1/valid_fraction``-th is held out), so a file cut short by a crash is split the same way
as the prefix of a complete one, and every non-empty file has a validation demo.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from robossl.errors import ConfigError

__all__ = ["DemoFile", "DemoWriter", "Episode", "is_valid_demo"]

_PARTIAL = ".partial"
#: How long a commit waits for a reader to release the file before it gives up (seconds).
_LOCK_WAIT_S = 30.0


def is_valid_demo(index: int, valid_fraction: float) -> bool:
    """Whether demo ``index`` is held out: exactly ``ceil(n * valid_fraction)`` of the first n.

    ``valid_fraction`` 0 holds nothing out.
    """
    return math.ceil((index + 1) * valid_fraction) > math.ceil(index * valid_fraction)


@dataclass(frozen=True)
class Episode:
    """One demonstration as stored: observations by key, ``actions (T, 7)``, rewards, dones."""

    obs: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    attrs: dict[str, Any]

    def __len__(self) -> int:
        return int(self.actions.shape[0])


class DemoWriter:
    """Append placing demonstrations to ``path``, committing each one before returning.

    Args:
        path: the HDF5 file; created with its folder when missing, continued when present.
        env_args: how the demonstrations were made (simulator, its kwargs, collection
            options), stored as JSON in ``data.attrs["env_args"]``. A file that exists must
            hold the same ``env_args``: demonstrations of two settings never share a file.
        valid_fraction: share of demos listed in ``mask/valid`` (see :func:`is_valid_demo`).

    Raises:
        ConfigError: the file exists but is not a demonstrations file of these ``env_args``.
    """

    def __init__(
        self, path: str | os.PathLike[str], env_args: Mapping[str, Any], valid_fraction: float = 0.1
    ):
        if not 0.0 <= valid_fraction < 1.0:
            raise ConfigError(f"valid_fraction must lie in [0, 1), got {valid_fraction}")
        self.path = Path(path)
        self.env_args = json.loads(json.dumps(dict(env_args)))
        self.valid_fraction = valid_fraction
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._open() as f:
            data = f.require_group("data")
            if "env_args" in data.attrs:
                stored = json.loads(data.attrs["env_args"])
                if stored != self.env_args:
                    raise ConfigError(
                        f"{self.path} holds demonstrations of other settings: stored env_args "
                        f"{stored}, this collection {self.env_args}; use another file"
                    )
            else:
                data.attrs["env_args"] = json.dumps(self.env_args)
                data.attrs["total"] = 0
                data.attrs["failures"] = json.dumps({})
            for name in [n for n in data if n.startswith(_PARTIAL)]:
                del data[name]  # the episode a killed writer was writing
            self._num_demos = _count_demos(data)

    @property
    def num_demos(self) -> int:
        """Committed demonstrations in the file (a rerun continues from here)."""
        return self._num_demos

    def failures(self) -> dict[str, int]:
        """Discarded episodes by cause, over every run that wrote to this file."""
        with h5py.File(self.path, "r") as f:
            return json.loads(f["data"].attrs["failures"])

    def add(
        self,
        obs: Mapping[str, np.ndarray],
        actions: np.ndarray,
        rewards: np.ndarray | None = None,
        dones: np.ndarray | None = None,
        attrs: Mapping[str, Any] | None = None,
    ) -> int:
        """Write one demonstration and commit it; returns its index ``N`` (``demo_N``).

        ``rewards`` default to 1 at the last step (the object is placed), ``dones`` likewise.
        ``attrs`` (plain numbers and strings) are stored on the demo group.
        """
        actions = np.asarray(actions, np.float32)
        steps = actions.shape[0]
        if actions.ndim != 2 or steps == 0:
            raise ValueError(f"actions must have shape (T, A) with T > 0, got {actions.shape}")
        for key, value in obs.items():
            if np.shape(value)[0] != steps:
                raise ValueError(f"obs/{key} has {np.shape(value)[0]} steps, actions {steps}")
        last = np.zeros(steps, np.float32)
        last[-1] = 1.0
        rewards = last if rewards is None else np.asarray(rewards, np.float32)
        dones = last.astype(np.uint8) if dones is None else np.asarray(dones, np.uint8)
        index = self._num_demos
        with self._open() as f:
            data = f["data"]
            staging = data.create_group(f"{_PARTIAL}_{index}")
            for key, value in obs.items():
                value = np.asarray(value)
                chunks = (1, *value.shape[1:]) if value.ndim > 1 else None
                staging.create_dataset(f"obs/{key}", data=value, chunks=chunks)
            staging.create_dataset("actions", data=actions)
            staging.create_dataset("rewards", data=rewards)
            staging.create_dataset("dones", data=dones)
            staging.attrs["num_samples"] = steps
            for key, value in (attrs or {}).items():
                staging.attrs[key] = value
            f.flush()
            data.move(staging.name, f"demo_{index}")
            data.attrs["total"] = int(data.attrs["total"]) + steps
            self._write_masks(f, index + 1)
            f.flush()
        self._num_demos = index + 1
        return index

    def count_failure(self, cause: str) -> None:
        """Record one discarded episode of ``cause`` (kept in the file across reruns)."""
        with self._open() as f:
            data = f["data"]
            failures = json.loads(data.attrs["failures"])
            failures[cause] = failures.get(cause, 0) + 1
            data.attrs["failures"] = json.dumps(failures, sort_keys=True)

    def _open(self) -> h5py.File:
        """Open for appending; wait out a reader that holds the file's lock.

        HDF5 locks a file while anyone has it open, so a reader looking at the progress
        (``DemoFile``, h5ls) would otherwise make the next commit fail and stop collection.
        """
        deadline = time.monotonic() + _LOCK_WAIT_S
        while True:
            try:
                return h5py.File(self.path, "a")
            except OSError as err:
                if "unable to lock file" in str(err) and time.monotonic() < deadline:
                    time.sleep(0.05)
                    continue
                raise ConfigError(
                    f"{self.path} is not a readable HDF5 demonstrations file ({err}); move it "
                    "aside or choose another file"
                ) from None

    def _write_masks(self, f: h5py.File, count: int) -> None:
        names = {"train": [], "valid": []}
        for i in range(count):
            names["valid" if is_valid_demo(i, self.valid_fraction) else "train"].append(i)
        mask = f.require_group("mask")
        for split, indices in names.items():
            if split in mask:
                del mask[split]
            mask.create_dataset(split, data=np.array([f"demo_{i}" for i in indices], "S"))


class DemoFile:
    """Read a demonstrations file back, refusing one that does not fit the caller.

    Args:
        path: the HDF5 file :class:`DemoWriter` wrote.
        obs_shapes: the observation keys and per-step shapes the caller needs, e.g.
            ``{"wrist_rgb": (128, 128, 3)}``; None accepts what the file holds.
        action_dim: the action size the caller needs (None: any).

    Raises:
        ConfigError: naming the file, when it is missing, truncated or not HDF5, holds no
            demonstration, or holds another task's demonstrations (keys or shapes differ).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        obs_shapes: Mapping[str, Sequence[int]] | None = None,
        action_dim: int | None = None,
    ):
        self.path = Path(path)
        if not self.path.is_file():
            raise ConfigError(f"demonstrations file {self.path} does not exist")
        try:
            with h5py.File(self.path, "r") as f:
                self._read_header(f)
        except (OSError, KeyError, RuntimeError) as err:
            raise ConfigError(
                f"demonstrations file {self.path} is truncated or not an HDF5 file ({err}); "
                "delete it to collect again"
            ) from None
        if self.num_demos == 0:
            raise ConfigError(
                f"demonstrations file {self.path} holds zero demonstrations; collect some "
                "first (dataset.num_demos > 0)"
            )
        self._check(obs_shapes, action_dim)

    def _read_header(self, f: h5py.File) -> None:
        if "data" not in f or "env_args" not in f["data"].attrs:
            raise ConfigError(
                f"{self.path} is not a demonstrations file: it has no data group with env_args "
                f"(found {sorted(f)})"
            )
        data = f["data"]
        self.env_args: dict[str, Any] = json.loads(data.attrs["env_args"])
        self.failures: dict[str, int] = json.loads(data.attrs.get("failures", "{}"))
        self.num_demos = _count_demos(data)
        self.lengths = [int(data[f"demo_{i}"].attrs["num_samples"]) for i in range(self.num_demos)]
        self._masks = {
            split: sorted(int(n.decode().split("_")[1]) for n in f["mask"][split][()])
            for split in ("train", "valid")
            if "mask" in f and split in f["mask"]
        }
        if self.num_demos:
            first = data["demo_0"]
            self.obs_keys = sorted(first["obs"])
            self.obs_shapes = {k: tuple(first["obs"][k].shape[1:]) for k in self.obs_keys}
            self.action_dim = int(first["actions"].shape[1])

    def _check(self, obs_shapes, action_dim) -> None:
        if obs_shapes is not None:
            wanted = {k: tuple(int(d) for d in s) for k, s in obs_shapes.items()}
            found = {k: self.obs_shapes[k] for k in self.obs_keys}
            if any(found.get(k) != s for k, s in wanted.items()):
                raise ConfigError(
                    f"demonstrations file {self.path} holds another task's demonstrations: "
                    f"observations {found}, expected {wanted}; collect demonstrations for "
                    "this task into another file"
                )
        if action_dim is not None and self.action_dim != action_dim:
            raise ConfigError(
                f"demonstrations file {self.path} has {self.action_dim}-d actions, expected "
                f"{action_dim}"
            )

    def mask(self, split: str) -> list[int]:
        """Indices of the demos listed in ``mask/<split>`` (``"train"`` or ``"valid"``)."""
        if split not in ("train", "valid"):
            raise ConfigError(f"mask split must be 'train' or 'valid', got {split!r}")
        return list(self._masks.get(split, []))

    def episode(self, index: int, keys: Sequence[str] | None = None) -> Episode:
        """Demo ``index`` read into memory (observations of ``keys``; None: all)."""
        if not 0 <= index < self.num_demos:
            raise IndexError(f"demo {index} not in {self.path} ({self.num_demos} demos)")
        try:
            with h5py.File(self.path, "r") as f:
                demo = f[f"data/demo_{index}"]
                return Episode(
                    obs={k: demo["obs"][k][()] for k in (keys or self.obs_keys)},
                    actions=demo["actions"][()],
                    rewards=demo["rewards"][()],
                    dones=demo["dones"][()],
                    attrs={k: _plain(v) for k, v in demo.attrs.items()},
                )
        except (OSError, KeyError) as err:
            raise ConfigError(f"demo {index} of {self.path} is unreadable ({err})") from None


def _count_demos(data: h5py.Group) -> int:
    """Committed demos are ``demo_0 .. demo_{n-1}``; a gap would mean a damaged file."""
    n = 0
    while f"demo_{n}" in data:
        n += 1
    return n


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value
