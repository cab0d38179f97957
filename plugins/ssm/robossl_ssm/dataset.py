"""Rollout datasets of chapter 3: episodes of a simulator under a fixed Gaussian random policy.

Sections 3.9 and 3.10.1 train on trajectories collected with actions drawn from a fixed
Gaussian (pendulum 2048 x 32, reacher 1024 x 15, pushing 4800 x 16, 10% held out). Collection
renders every frame (~15-40 ms each here), so it runs in worker processes, each holding one
environment, with a progress bar, and the result is cached by the core (``robossl.cache``):
parallel sweep jobs generate once, later runs only load.

Every episode ``i`` is a pure function of ``(seed, i)`` (its initial state and its actions), so
the data do not depend on how many workers collected them.

Batches are dicts of float32 tensors: ``image (B, T, 1, 64, 64)`` in [0, 1], ``action (B, T, m)``
(``action[t]`` is applied after frame ``t``), ``state (B, T, k)`` (evaluation only) and, for
pushing, ``proprio``/``force_torque (B, T, 32, 6)``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Annotated, Any

import lightning as L
import numpy as np
import torch
from annotated_types import Ge, Gt, Lt
from torch.utils.data import DataLoader, Dataset

from robossl.cache import get_or_build
from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec
from robossl.validation import FiniteFloat, NonNegativeFloat, NonNegativeInt, PositiveInt
from robossl_ssm.simulators.rollouts import collect_rollouts, probe_simulator

__all__ = [
    "EpisodeDataModule",
    "RolloutDataModule",
    "RolloutDataset",
    "batches",
    "check_modalities",
]

#: Bump when the collection code changes what is written (invalidates cached entries).
DATA_VERSION = "1"
WINDOW_KEYS = ("proprio", "force_torque")

AtLeastTwo = Annotated[int, Ge(2)]
OpenFraction = Annotated[float, Gt(0), Lt(1)]


def batches(
    loader: Iterable[dict], max_batches: int | None = None, device: Any = None
) -> Iterator[dict]:
    """The first ``max_batches`` batches of ``loader`` (None: all), tensors on ``device``.

    ``device`` None leaves them where the loader made them (the CPU).
    """
    for i, batch in enumerate(loader):
        if max_batches is not None and i >= max_batches:
            return
        yield {
            k: v.to(device) if torch.is_tensor(v) and device is not None else v
            for k, v in batch.items()
        }


def check_modalities(arrays: Mapping[str, Any], window: int | None = None) -> tuple[int, int]:
    """Check that every modality has the same episodes and steps, and windows agree in rate.

    Args:
        arrays: ``image (N, T, ...)``, ``action (N, T, m)``, optionally ``state`` and the
            high-rate windows ``proprio``/``force_torque (N, T, W, 6)``.
        window: the number of high-rate samples per frame the caller expects, or None.

    Returns:
        ``(N, T)``.

    Raises:
        ConfigError: lengths or rates disagree; the message lists every shape.
    """
    shapes = {k: tuple(v.shape) for k, v in arrays.items()}
    if "image" not in shapes:
        raise ConfigError(f"rollouts need an 'image' modality, got {sorted(shapes)}")
    lead = {k: s[:2] for k, s in shapes.items()}
    if len(set(lead.values())) != 1:
        raise ConfigError(
            f"modalities disagree in (episodes, steps): {lead}; every modality needs one entry "
            "per frame (resample the high-rate signals into per-frame windows)"
        )
    windows = {k: shapes[k][2] for k in WINDOW_KEYS if k in shapes}
    expected = set(windows.values()) | ({window} if window is not None and windows else set())
    if len(expected) > 1:
        raise ConfigError(
            f"high-rate modalities disagree in samples per frame: {windows}"
            + (f", expected window={window}" if window is not None else "")
            + "; set dataset.window to the simulator's substeps (samples per frame)"
        )
    return lead["image"]


class RolloutDataset(Dataset):
    """Episodes as float32 tensors; an optional random crop of ``window`` steps (training)."""

    def __init__(
        self, arrays: Mapping[str, np.ndarray], index: np.ndarray, window: int | None, seed: int = 0
    ):
        self.arrays, self.index, self.window = arrays, index, window
        self._rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        episode = self.index[i]
        length = self.arrays["image"].shape[1]
        start = 0
        if self.window is not None and self.window < length:
            start = int(self._rng.integers(0, length - self.window + 1))
        steps = slice(start, length if self.window is None else start + self.window)
        item = {
            k: torch.from_numpy(np.array(v[episode, steps], np.float32))
            for k, v in self.arrays.items()
        }
        item["image"] = (item["image"] / 255.0).unsqueeze(-3)
        return item


class EpisodeDataModule(L.LightningDataModule):
    """Episodes kept as arrays in a cache entry, split into training and held-out episodes.

    What models and evaluators read is the same whatever made the episodes (simulated
    rollouts, recorded pushes): ``image``, ``action``, ``state`` and the high-rate windows.
    A subclass names its cache entry (:attr:`cache_name`, :attr:`data_version`), says what
    determines its data (:meth:`cache_config`) and builds the arrays (:meth:`build_arrays`).

    Args:
        cache_dir: dataset cache folder (injected).
        seed: the seed of the split and of the training loader's order.
        val_fraction: share held out for validation and testing (the dissertation's 10%).
        batch_size: episodes per batch.
        train_window: train on random crops of this many steps (None: whole episodes).
        window: expected high-rate samples per frame of the windows (None: accept the data's).
        loader_workers: DataLoader worker processes.
    """

    cache_name = ""
    data_version = ""

    def __init__(
        self,
        cache_dir: str,
        seed: int,
        val_fraction: float,
        batch_size: int,
        train_window: int | None,
        window: int | None,
        loader_workers: int,
    ):
        super().__init__()
        self.cache_dir, self.seed = cache_dir, seed
        self.val_fraction, self.batch_size = val_fraction, batch_size
        self.train_window, self.window = train_window, window
        self.loader_workers = loader_workers
        self.arrays: dict[str, np.ndarray] | None = None
        self.meta: dict[str, Any] = {}

    # -- cache ------------------------------------------------------------------------------
    def cache_config(self) -> dict[str, Any]:
        """Everything that determines the data, hashed into the cache entry's name."""
        raise NotImplementedError

    def build_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The episodes' arrays, and what ``meta.json`` records beside their keys (at least
        ``state_names``)."""
        raise NotImplementedError

    def prepare_data(self) -> None:
        """Build (or find in the cache) the episodes; runs on one process per node."""
        self._entry()

    def _entry(self) -> Path:
        return get_or_build(
            self.cache_dir, self.cache_name, self.cache_config(), self.data_version, self._build
        )

    def _build(self, folder: Path) -> None:
        arrays, meta = self.build_arrays()
        check_modalities(arrays, self.window)
        for key, value in arrays.items():
            dtype = np.uint8 if key == "image" else np.float32
            np.save(folder / f"{key}.npy", value.astype(dtype), allow_pickle=False)
        meta = {"keys": sorted(arrays), **meta}
        (folder / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")

    def setup(self, stage: str | None = None) -> None:
        """Load the cached arrays and split episodes into train / held out."""
        if self.arrays is not None:
            return
        entry = self._entry()
        self.meta = json.loads((entry / "meta.json").read_text())
        self.arrays = {
            k: np.load(entry / f"{k}.npy", mmap_mode="r", allow_pickle=False)
            for k in self.meta["keys"]
        }
        count, _ = check_modalities(self.arrays, self.window)
        held = max(1, int(round(self.val_fraction * count)))
        if held >= count:
            raise ConfigError(
                f"dataset.val_fraction={self.val_fraction} of {count} episodes leaves no "
                "episode to train on; lower it or use more episodes"
            )
        order = np.random.default_rng(self.seed).permutation(count)
        self.val_index, self.train_index = np.sort(order[:held]), np.sort(order[held:])

    # -- what models and evaluators read ----------------------------------------------------
    @property
    def action_dim(self) -> int:
        """Control size m."""
        return int(self._loaded()["action"].shape[-1])

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """``(1, H, W)`` of one frame as batched."""
        return (1, *self._loaded()["image"].shape[2:])

    @property
    def state_names(self) -> list[str]:
        """Names of the ground-truth state columns (evaluation only)."""
        self._loaded()
        return list(self.meta["state_names"])

    @property
    def modalities(self) -> list[str]:
        """Observation keys of a batch besides ``action`` and ``state``."""
        return [k for k in self._loaded() if k not in ("action", "state")]

    def _loaded(self) -> dict[str, np.ndarray]:
        if self.arrays is None:
            self.setup()
        return self.arrays

    def train_dataloader(self) -> DataLoader:
        """Shuffled training episodes (random crops when ``train_window`` is set)."""
        data = RolloutDataset(self._loaded(), self.train_index, self.train_window, self.seed)
        return self._loader(data, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        """The held-out episodes, whole, in a fixed order."""
        return self._loader(RolloutDataset(self._loaded(), self.val_index, None), shuffle=False)

    def test_dataloader(self) -> DataLoader:
        """The held-out episodes (the dissertation evaluates on its 10% held out)."""
        return self.val_dataloader()

    def test_batches(self, max_batches: int | None = None, device: Any = None) -> Iterator[dict]:
        """What evaluators score on: held-out batches on ``device``, at most ``max_batches``.

        Loads the cached data first if the run has not (``fit=false`` runs).
        """
        return batches(self.test_dataloader(), max_batches, device)

    def train_batches(self, max_batches: int | None = None, device: Any = None) -> Iterator[dict]:
        """What evaluators fit probes on: training batches (shuffled, seeded: the same
        batches on every call) on ``device``, at most ``max_batches``."""
        return batches(self.train_dataloader(), max_batches, device)

    def _loader(self, data: Dataset, shuffle: bool) -> DataLoader:
        generator = torch.Generator().manual_seed(self.seed)
        return DataLoader(
            data,
            batch_size=self.batch_size,
            shuffle=shuffle,
            num_workers=self.loader_workers,
            generator=generator,
            persistent_workers=self.loader_workers > 0,
        )


class RolloutDataModule(EpisodeDataModule):
    """Rollouts of the run's simulator, collected once and cached (plugin ``ssm.rollouts``).

    Args:
        simulator: the run's simulator (injected by the core).
        cache_dir: dataset cache folder (injected).
        seed: run seed (injected); with the sizes it determines every episode.
        num_episodes: episodes to collect (train + held out).
        episode_length: frames per episode.
        val_fraction: share held out for validation and testing (the dissertation's 10%).
        batch_size: episodes per batch.
        train_window: train on random crops of this many steps (None: whole episodes);
            validation and test always see whole episodes.
        action_mean: Gaussian policy mean, in half-ranges of the action spec (scalar or per
            dimension).
        action_std: Gaussian policy standard deviation, same units.
        window: expected high-rate samples per frame of ``proprio``/``force_torque``, checked
            against the data (None: accept the simulator's).
        num_workers: collection processes (0: collect in this process).
        loader_workers: DataLoader worker processes.
        data_seed: seed of the collection; None uses the run seed (so seeds of a sweep differ
            in their data); set it to share one data set across seeds.
    """

    cache_name = "ssm-rollouts"
    data_version = DATA_VERSION

    def __init__(
        self,
        simulator: SimulatorSpec | None = None,
        cache_dir: str = "data/cache",
        seed: int = 0,
        num_episodes: AtLeastTwo = 64,
        episode_length: AtLeastTwo = 16,
        val_fraction: OpenFraction = 0.1,
        batch_size: PositiveInt = 32,
        train_window: AtLeastTwo | None = None,
        action_mean: FiniteFloat | list[FiniteFloat] = 0.0,
        action_std: NonNegativeFloat | list[NonNegativeFloat] = 0.5,
        window: PositiveInt | None = None,
        num_workers: NonNegativeInt = 2,
        loader_workers: NonNegativeInt = 0,
        data_seed: int | None = None,
    ):
        if simulator is None:
            raise ConfigError(
                "dataset ssm.rollouts needs a simulator: select one with simulator=ssm_pendulum "
                "(or ssm_reacher, ssm_pushing)"
            )
        _check_relations(num_episodes, episode_length, val_fraction, train_window)
        super().__init__(
            cache_dir,
            seed if data_seed is None else data_seed,
            val_fraction,
            batch_size,
            train_window,
            window,
            loader_workers,
        )
        self.simulator = simulator
        self.num_episodes, self.episode_length = num_episodes, episode_length
        self.action_mean, self.action_std = action_mean, action_std
        self.num_workers = num_workers

    def cache_config(self) -> dict[str, Any]:
        """Everything that determines the data, hashed into the cache entry's name."""
        return {
            **self.simulator.cache_key(),
            "num_episodes": self.num_episodes,
            "episode_length": self.episode_length,
            "seed": self.seed,
            "action_mean": self.action_mean,
            "action_std": self.action_std,
        }

    def build_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Collect the rollouts; the simulator's action shape and state names go to meta."""
        arrays = collect_rollouts(
            self.simulator,
            self.num_episodes,
            self.episode_length,
            self.seed,
            self.action_mean,
            self.action_std,
            self.num_workers,
        )
        return arrays, probe_simulator(self.simulator)


def _check_relations(num_episodes, episode_length, val_fraction, train_window) -> None:
    """The checks between arguments (each argument alone is checked by its annotation)."""
    if train_window is not None and train_window > episode_length:
        raise ConfigError(
            f"dataset.train_window={train_window} exceeds dataset.episode_length="
            f"{episode_length}; use a window no longer than the episodes (or null)"
        )
    if round(val_fraction * num_episodes) >= num_episodes:
        raise ConfigError(
            f"dataset.val_fraction={val_fraction} of {num_episodes} episodes leaves no "
            "episode to train on; lower it or collect more episodes"
        )
