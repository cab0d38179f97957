"""``pvp.demos``: PvP placing demonstrations, collected in worker processes, cached, served.

Collection is the expensive, fragile part (a few seconds of simulation per episode, some
episodes failing by design), so it is built to survive being stopped: workers run cycles
(:class:`~robossl_pvp.collection.Collector`), the main process commits each successful
episode to a work file beside the cache entry (:class:`~robossl_pvp.demos.DemoWriter`) and
counts the failures by cause, in episode order. A SIGKILL loses at most the episodes in
flight; the next run with the same settings continues that file at the next episode. When
``num_demos`` episodes are in, the file moves into the cache entry
(``robossl.cache.get_or_build``, which builds in a temporary folder it would delete after a
kill, hence the work file outside it) and every later run only reads it.

Episode ``k`` of a collection is a pure function of ``(seed, k)``, so the data do not
depend on the number of workers. A batch is ``frames (B, 12, S, S)`` float32 in [0, 1] (the
current and three previous wrist frames, oldest first, the first step padded with copies of
the first frame, as the policy stacks them) and ``action (B, 7)`` float32, raw: the policy
normalises with :meth:`PvPDemos.action_stats`.
"""

from __future__ import annotations

import dataclasses
import functools
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

import lightning as L
import numpy as np
import torch
from annotated_types import Ge, Lt
from torch.utils.data import DataLoader, Dataset

from robossl.cache import cache_key, get_or_build
from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec, episode_seed, map_episodes
from robossl.validation import NonNegativeInt, PositiveFloat, PositiveInt
from robossl_pvp.collection import CollectionConfig, Collector, EpisodeResult
from robossl_pvp.demos import DemoFile, DemoWriter
from robossl_pvp.kinesthetic import KinestheticConfig, record_demos
from robossl_pvp.retrieval import RetrievalConfig

__all__ = ["PvPDemos"]

#: Bump when the collection code changes what is written (invalidates cached entries).
DATA_VERSION = "5"
NUM_FRAMES = 4
DEMOS = "demos.hdf5"

ValidFraction = Annotated[float, Ge(0), Lt(1)]


# -- serving -----------------------------------------------------------------------------------
class FrameWindows(Dataset):
    """Every step of the given episodes as (stacked frames, action, step index)."""

    def __init__(self, frames: list[np.ndarray], actions: list[np.ndarray]):
        self.frames, self.actions = frames, actions
        self.index = [(e, t) for e, a in enumerate(actions) for t in range(len(a))]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        episode, t = self.index[i]
        steps = np.clip(np.arange(t - NUM_FRAMES + 1, t + 1), 0, None)
        window = self.frames[episode][steps]  # (4, S, S, 3), oldest first
        stacked = torch.from_numpy(np.concatenate(list(window), axis=-1))
        return {
            "frames": stacked.permute(2, 0, 1).float().div_(255.0),
            "action": torch.from_numpy(self.actions[episode][t].astype(np.float32)),
            "step": torch.tensor(t),
        }


class PvPDemos(L.LightningDataModule):
    """Placing demonstrations collected by PvP, cached, as stacked wrist frames and actions.

    ``source=kinesthetic`` serves Fig 5.8's baseline instead: the scripted variable-path
    teacher (:mod:`robossl_pvp.kinesthetic`), its own pace, path, aim and gripper timing.
    Episode ``k`` is the same whatever ``num_demos`` is, so a smaller set is the start of a
    larger one (nested subsets, as Fig 5.8 needs).

    Args:
        simulator: the run's simulator (injected), e.g. ``pvp.dish_rack``.
        cache_dir: dataset cache folder (injected).
        seed: run seed (injected); with the options it determines every episode.
        num_demos: successful episodes to collect (train + valid).
        target: what to pick ("plates", "blue plate", "objects", ...).
        ccg: compliant control for grasping.
        tactile_regrasp: tactile regrasping.
        noise: noise-augmented collection (section 5.3.2).
        max_attempts: episodes to try at most (None: 4 x num_demos).
        valid_fraction: share of demos held out for validation (demo 0 among them).
        batch_size: samples per batch.
        num_workers: collection processes (0: collect in this process).
        loader_workers: DataLoader worker processes.
        data_seed: seed of the collection; None uses the run seed.
        source: ``pvp`` (the robot's own reversed retrievals) or ``kinesthetic`` (the
            scripted variable-path teacher standing in for kinesthetic teaching).
        planner: the grasp planner (``CollectionConfig.planner``): ``mesh`` plans on the
            simulator's meshes and poses (an oracle of the object's shape and pose),
            ``point_cloud`` on the scene camera's view, as the uninterrupted cycle does.
        retrieval_speed: the retrieval's translational pace (m/s,
            :class:`~robossl_pvp.retrieval.RetrievalConfig`); the placing evaluators pick
            the same way, so their starts are the demonstrations' kind.
    """

    def __init__(
        self,
        simulator: SimulatorSpec | None = None,
        cache_dir: str = "data/cache",
        seed: int = 0,
        num_demos: PositiveInt = 16,
        target: str = "plates",
        ccg: bool = True,
        tactile_regrasp: bool = True,
        noise: bool = False,
        max_attempts: PositiveInt | None = None,
        valid_fraction: ValidFraction = 0.1,
        batch_size: PositiveInt = 32,
        num_workers: NonNegativeInt = 2,
        loader_workers: NonNegativeInt = 0,
        data_seed: int | None = None,
        source: Literal["pvp", "kinesthetic"] = "pvp",
        planner: Literal["mesh", "point_cloud"] = "mesh",
        retrieval_speed: PositiveFloat = RetrievalConfig.speed,
    ):
        super().__init__()
        if simulator is None:
            raise ConfigError(
                "dataset pvp.demos needs a simulator: select one with simulator=pvp_dish_rack "
                "(or pvp_table_setting)"
            )
        self.simulator, self.cache_dir = simulator, cache_dir
        self.num_demos = num_demos
        self.config = CollectionConfig(
            target=target,
            ccg=ccg,
            tactile_regrasp=tactile_regrasp,
            noise=noise,
            planner=planner,
            retrieval=RetrievalConfig(speed=retrieval_speed),
        )
        self.max_attempts = max_attempts or 4 * num_demos
        self.valid_fraction, self.batch_size = valid_fraction, batch_size
        self.num_workers, self.loader_workers = num_workers, loader_workers
        self.seed = seed if data_seed is None else data_seed
        self.source = source
        self.kinesthetic = KinestheticConfig()
        self._demos: DemoFile | None = None
        self._data: dict[str, list[np.ndarray]] | None = None

    # -- collection and cache ---------------------------------------------------------------
    def cache_config(self) -> dict[str, Any]:
        """Everything that determines the data, hashed into the cache entry's name."""
        options = dataclasses.asdict(self.config)
        config = {
            **self.simulator.cache_key(),
            "num_demos": self.num_demos,
            "seed": self.seed,
            "collection": options,
            "valid_fraction": self.valid_fraction,
        }
        if self.source == "kinesthetic":  # PvP entries keep the keys they had before sources
            teacher = dataclasses.asdict(self.kinesthetic)
            config.update(source=self.source, kinesthetic=teacher)
        return config

    @property
    def work_file(self) -> Path:
        """Where an unfinished collection of these settings lives (continued by a rerun)."""
        key = cache_key(self.cache_config(), DATA_VERSION)[:16]
        return Path(self.cache_dir) / f"pvp-demos-{key}.collecting.hdf5"

    def prepare_data(self) -> None:
        """Collect (or find in the cache) the demonstrations; runs on one process per node."""
        self._entry()

    def _entry(self) -> Path:
        return get_or_build(
            self.cache_dir, "pvp-demos", self.cache_config(), DATA_VERSION, self._build
        )

    def _build(self, folder: Path) -> None:
        if self.source == "kinesthetic":
            self._record_kinesthetic()
        else:
            self._collect_pvp()
        shutil.move(self.work_file, folder / DEMOS)

    def _collect_pvp(self) -> None:
        collect_demos(
            self.simulator,
            self.work_file,
            self.num_demos,
            self.config,
            self.seed,
            self.cache_config(),
            self.max_attempts,
            self.num_workers,
            self.valid_fraction,
        )

    def _record_kinesthetic(self) -> None:
        """The scripted variable-path teacher's demonstrations."""
        record_demos(
            self.simulator,
            self.work_file,
            self.num_demos,
            self.config,
            self.seed,
            self.kinesthetic,
            self.cache_config(),
            self.max_attempts,
            self.valid_fraction,
        )

    def setup(self, stage: str | None = None) -> None:
        """Open the cached file and load its episodes into memory."""
        if self._data is not None:
            return
        self._demos = DemoFile(self._entry() / DEMOS, action_dim=7)
        episodes = [self._demos.episode(i, ["wrist_rgb"]) for i in range(self._demos.num_demos)]
        self._data = {
            "frames": [e.obs["wrist_rgb"] for e in episodes],
            "actions": [e.actions for e in episodes],
        }

    # -- what models and evaluators read ----------------------------------------------------
    @property
    def demo_file(self) -> DemoFile:
        """The demonstrations (``DemoFile``: episodes, masks, env_args, failures)."""
        self._loaded()
        return self._demos

    def collection_stats(self) -> dict[str, Any]:
        """Demonstrations collected, episodes run, and failures by cause (Fig 5.7's counts)."""
        demos = self.demo_file
        failures = dict(demos.failures)
        return {
            "demos": demos.num_demos,
            "episodes": demos.num_demos + sum(failures.values()),
            "failures": failures,
            "mean_length": float(np.mean(demos.lengths)),
        }

    def action_stats(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-dimension ``(low, high)`` of the training actions (the policy's normaliser)."""
        train = np.concatenate([self._loaded()["actions"][i] for i in self._split("train")])
        return train.min(0), train.max(0)

    def train_actions(self) -> list[np.ndarray]:
        """The training demonstrations' ``(T_i, 7)`` actions (the mean-trajectory baseline's)."""
        return [self._loaded()["actions"][i] for i in self._split("train")]

    def train_seeds(self) -> list[int]:
        """The episode seeds of the training demonstrations: their own start states."""
        demos = self.demo_file
        return [int(demos.episode(i, ["wrist_rgb"]).attrs["seed"]) for i in self._split("train")]

    @property
    def image_size(self) -> int:
        """Side S of the wrist frames."""
        return int(self._loaded()["frames"][0].shape[1])

    def _loaded(self) -> dict[str, list[np.ndarray]]:
        if self._data is None:
            self.setup()
        return self._data

    def _split(self, split: str) -> list[int]:
        indices = self.demo_file.mask(split)
        if not indices:
            raise ConfigError(
                f"the {split} split of {self.demo_file.path} is empty ({self.demo_file.num_demos} "
                "demos); collect more (dataset.num_demos) or change dataset.valid_fraction"
            )
        return indices

    def _windows(self, split: str) -> FrameWindows:
        data = self._loaded()
        indices = self._split(split)
        return FrameWindows(
            [data["frames"][i] for i in indices], [data["actions"][i] for i in indices]
        )

    def train_dataloader(self) -> DataLoader:
        """Shuffled training steps."""
        generator = torch.Generator().manual_seed(self.seed)
        return DataLoader(
            self._windows("train"),
            self.batch_size,
            shuffle=True,
            num_workers=self.loader_workers,
            generator=generator,
        )

    def val_dataloader(self) -> DataLoader:
        """The held-out demonstrations' steps, in order."""
        return DataLoader(
            self._windows("valid"), self.batch_size, shuffle=False, num_workers=self.loader_workers
        )


# -- many episodes: the core's worker pool, one writer -------------------------------------
def _run_episode(collector: Collector, item: tuple[int, int]) -> tuple[int, EpisodeResult]:
    seed, episode = item
    return episode, collector.collect_episode(episode_seed(seed, episode))


def _results(
    simulator: SimulatorSpec, config: CollectionConfig, seed: int, start: int, num_workers: int
) -> Iterator[tuple[int, EpisodeResult]]:
    """Episodes ``start, start+1, ...`` in order, from ``num_workers`` processes (0: here)."""
    episodes = ((seed, k) for k in range(start, 2**62))
    init = functools.partial(Collector, config=config)
    return map_episodes(simulator, init, _run_episode, episodes, num_workers)


def collect_demos(
    simulator: SimulatorSpec,
    path: str | Path,
    num_demos: int,
    config: CollectionConfig,
    seed: int,
    env_args: dict[str, Any],
    max_attempts: int,
    num_workers: int = 2,
    valid_fraction: float = 0.1,
    progress: bool = True,
) -> DemoWriter:
    """Collect successful episodes into ``path`` until it holds ``num_demos``.

    Workers each hold one environment and a :class:`Collector`; this process alone writes
    the file, in episode order (``imap``), so the committed and failed episodes are always
    a prefix of the episode numbers. The file is continued where a previous (killed) run
    left it: numbering resumes after the committed and the counted-as-failed episodes.

    Raises:
        ConfigError: ``max_attempts`` episodes ran (over all runs) without enough successes;
            the message gives the failures by cause, and the file keeps what was collected.
    """
    from tqdm.auto import tqdm

    writer = DemoWriter(path, env_args, valid_fraction)
    failures = writer.failures()
    start = writer.num_demos + sum(failures.values())
    if writer.num_demos >= num_demos:
        return writer
    bar = tqdm(
        total=num_demos,
        initial=writer.num_demos,
        desc="pvp demos",
        unit="episode",
        disable=not progress,
    )
    with bar:
        bar.set_postfix(failures or {"failures": 0})
        for episode, result in _results(simulator, config, seed, start, num_workers):
            if result.cause is None:
                writer.add(result.obs, result.actions, attrs={**result.attrs, "episode": episode})
                bar.update(1)
            else:
                writer.count_failure(result.cause)
                failures[result.cause] = failures.get(result.cause, 0) + 1
                bar.set_postfix(failures)
            if writer.num_demos >= num_demos:
                return writer
            if episode + 1 >= max_attempts:
                raise ConfigError(
                    f"PvP collected {writer.num_demos} of {num_demos} demonstrations in "
                    f"{episode + 1} episodes (dataset.max_attempts={max_attempts}); failures by "
                    f"cause: {failures}. Kept in {path}; raise max_attempts to go on."
                )
    return writer
