"""The MIT pushing dataset (Yu et al. 2016) as episodes for the multimodal model (section 3.10.1).

The dataset is published as one HDF5 file per push (also zipped, one archive per surface and
object, as it downloads), named
``motion_surface=<surface>_shape=<object>_a=<acc>_v=<vel>_i=<side>_s=<point>_t=<angle>.h5``.
Each file holds three ``(n, 4)`` datasets, rows ``[time (s), ...]`` each sampled on its own
clock: ``tip_pose`` (pusher ``x, y`` in metres and its angle), ``object_pose`` (object ``x, y``
and yaw, from motion capture) and ``ft_wrench`` (force ``fx, fy`` in newtons and the torque
about the vertical).

The dissertation (section 3.10.1) uses ellipses ``ellip1-3`` on the surfaces ``abs``,
``delrin``, ``plywood`` and ``pu``: trajectories of 48 frames at 18 Hz, each frame with the
10 force and proprioceptive samples at 180 Hz that led up to it, proprioception the tip's
``x, y`` (2) and haptics ``fx, fy, tau_z`` (3), controls ``x, y`` position commands (2).
Building an episode from a push:

1. Each stream is put in time order, repeated timestamps dropped, the object's yaw unwrapped,
   and all three are linearly resampled at 180 Hz over the time they share.
2. A crop of ``episode_length`` frames (plus the next frame, whose tip position gives the last
   control) starts at a seeded random sample, as the authors' "random initial" crops.
3. Positions are taken relative to the object's position at the crop's first frame; the
   state is the object's ``x, y, yaw`` (yaw relative too), the regression target of Table 3.3.
4. Frames are rendered top-down (no images were recorded; the dissertation rendered them with
   the MCube lab's renderer): the plate from its pose and outline, the tip as a disc, 4x4
   supersampled to 64x64 gray. A flat rendering, not the realistic textures of Fig. 3.13.
5. The control of frame ``t`` is the tip's displacement to frame ``t + 1``: the pusher is
   position-controlled, so its recorded trajectory is the commanded one.

Tracking glitches of the motion capture (jumps of the yaw by multiples of pi/2, repaired by the
authors' preprocessing) are not repaired here; ``min_translation`` drops crops in which the
object hardly moves.
"""

from __future__ import annotations

import io
import re
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from annotated_types import Ge, Gt, Lt, MinLen

from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt
from robossl_ssm.dataset import EpisodeDataModule

__all__ = ["SHAPES", "MITPushingDataModule", "PushRecord", "episode_from_push", "read_pushes"]

#: Planar outlines of the dataset's objects: ``(kind, half-extent along x, along y)`` in
#: metres, from the object meshes that come with the data's rendering tools.
SHAPES: dict[str, tuple[str, float, float]] = {
    "ellip1": ("ellipse", 0.0524, 0.0524),
    "ellip2": ("ellipse", 0.0524, 0.0655),
    "ellip3": ("ellipse", 0.0524, 0.0786),
    "rect1": ("box", 0.045, 0.045),
    "rect2": ("box", 0.045, 0.05625),
    "rect3": ("box", 0.0675, 0.045),
}
#: Radius of the cylindrical pusher tip (m).
TIP_RADIUS = 0.0047
STREAMS = ("tip_pose", "object_pose", "ft_wrench")
STATE_NAMES = ["object_x", "object_y", "object_yaw"]
_NAME = re.compile(r"motion_surface=(?P<surface>[^_]+)_shape=(?P<shape>[^_]+)_")
_SUPERSAMPLE = 4

OpenFraction = Annotated[float, Gt(0), Lt(1)]
AtLeastTwo = Annotated[int, Ge(2)]


class PushRecord:
    """One push file's streams, ``(n, 4)`` arrays each, and its surface, object and name."""

    def __init__(self, name: str, surface: str, shape: str, streams: dict[str, np.ndarray]):
        self.name, self.surface, self.shape, self.streams = name, surface, shape, streams


def _push_files(root: Path) -> Iterator[tuple[str, Any]]:
    """``(name, opener)`` of every push file under ``root``, plain or inside zip archives,
    in a fixed (sorted) order; ``opener()`` gives something ``h5py.File`` reads."""
    for path in sorted(root.rglob("*")):
        if path.suffix == ".h5" and path.is_file():
            yield str(path.relative_to(root)), lambda path=path: path
        elif path.suffix == ".zip" and path.is_file():
            with zipfile.ZipFile(path) as archive:
                members = sorted(m for m in archive.namelist() if m.endswith(".h5"))
            for member in members:

                def opener(path=path, member=member):
                    with zipfile.ZipFile(path) as archive:
                        return io.BytesIO(archive.read(member))

                yield f"{path.relative_to(root)}:{member}", opener


def read_pushes(
    root: str | Path, surfaces: Sequence[str], shapes: Sequence[str]
) -> Iterator[PushRecord]:
    """The push files under ``root`` of the given surfaces and objects, read.

    Raises:
        ConfigError: ``root`` is missing, holds no push file of the selection, or a selected
            file lacks one of the three streams.
    """
    import h5py

    root = Path(root).expanduser()
    if not root.is_dir():
        raise ConfigError(
            f"dataset.root={root} is not a folder; download the MIT pushing dataset and set "
            "dataset.root to the folder holding its .h5 files or zip archives"
        )
    found = 0
    for name, opener in _push_files(root):
        match = _NAME.search(Path(name.split(":")[-1]).name)
        if match is None or match["surface"] not in surfaces or match["shape"] not in shapes:
            continue
        with h5py.File(opener(), "r") as f:
            missing = [k for k in STREAMS if k not in f]
            if missing:
                raise ConfigError(
                    f"{root / name} is not a push file of the MIT pushing dataset: it lacks "
                    f"{missing} (each push holds {list(STREAMS)}, rows [time, x, y, angle])"
                )
            streams = {k: np.asarray(f[k], dtype=np.float64) for k in STREAMS}
        found += 1
        yield PushRecord(name, match["surface"], match["shape"], streams)
    if not found:
        raise ConfigError(
            f"dataset.root={root} holds no push file of surfaces {list(surfaces)} and objects "
            f"{list(shapes)} (files named motion_surface=<surface>_shape=<object>_....h5, "
            "plain or in zip archives)"
        )


def resample(streams: dict[str, np.ndarray], rate: float) -> dict[str, np.ndarray]:
    """The three streams on one clock at ``rate`` Hz over the time they share.

    Returns ``(m, 3)`` arrays (the time column dropped); ``m`` is 0 when they share no time.
    """
    clean = {}
    for key, rows in streams.items():
        if rows.ndim != 2 or rows.shape[1] != 4 or len(rows) < 2:
            return {k: np.zeros((0, 3)) for k in streams}
        rows = rows[np.argsort(rows[:, 0], kind="stable")]
        rows = rows[np.r_[True, np.diff(rows[:, 0]) > 0]]
        clean[key] = rows
    clean["object_pose"][:, 3] = np.unwrap(clean["object_pose"][:, 3])
    start = max(rows[0, 0] for rows in clean.values())
    end = min(rows[-1, 0] for rows in clean.values())
    if end <= start:
        return {k: np.zeros((0, 3)) for k in clean}
    times = start + np.arange(int(np.floor((end - start) * rate)) + 1) / rate
    return {
        key: np.stack([np.interp(times, rows[:, 0], rows[:, c]) for c in (1, 2, 3)], -1)
        for key, rows in clean.items()
    }


def render_frame(
    shape: str, object_pose: np.ndarray, tip: np.ndarray, size: int, view: float
) -> np.ndarray:
    """A top-down ``(size, size)`` uint8 frame: plate bright, tip mid-gray, floor dark.

    ``object_pose`` is ``(x, y, yaw)`` and ``tip`` ``(x, y)`` in metres, relative to the view's
    centre; the view is ``view`` metres wide, ``x`` to the right and ``y`` up.
    """
    kind, ax, ay = SHAPES[shape]
    n = size * _SUPERSAMPLE
    coords = (np.arange(n) + 0.5) / n * view - view / 2
    x, y = np.meshgrid(coords, -coords)
    dx, dy = x - object_pose[0], y - object_pose[1]
    c, s = np.cos(object_pose[2]), np.sin(object_pose[2])
    u, v = c * dx + s * dy, -s * dx + c * dy  # in the object's frame
    if kind == "ellipse":
        plate = (u / ax) ** 2 + (v / ay) ** 2 <= 1.0
    else:
        plate = (np.abs(u) <= ax) & (np.abs(v) <= ay)
    pusher = (x - tip[0]) ** 2 + (y - tip[1]) ** 2 <= TIP_RADIUS**2
    image = np.where(pusher, 0.55, np.where(plate, 0.9, 0.15))
    image = image.reshape(size, _SUPERSAMPLE, size, _SUPERSAMPLE).mean((1, 3))
    return np.round(image * 255).astype(np.uint8)


def episode_from_push(
    push: PushRecord,
    episode_length: int,
    samples_per_frame: int,
    frame_rate: float,
    image_size: int,
    view: float,
    rng: np.random.Generator | None = None,
) -> dict[str, np.ndarray] | None:
    """One episode from a push (module docstring), or None when the push is too short.

    Args:
        rng: draws the crop's start among those that fit; None starts at the earliest.

    Returns:
        ``image (T, size, size)`` uint8, ``action (T, 2)``, ``state (T, 3)``,
        ``proprio (T, W, 2)``, ``force_torque (T, W, 3)`` with ``W = samples_per_frame``.
    """
    W, T = samples_per_frame, episode_length
    data = resample(push.streams, frame_rate * W)
    # the first frame needs W - 1 samples before it; T more frames follow (the last gives
    # the last control)
    room = len(data["tip_pose"]) - (W - 1) - (W * T + 1)
    if room < 0:
        return None
    first = W - 1 + (0 if rng is None else int(rng.integers(0, room + 1)))
    frames = first + W * np.arange(T + 1)
    origin = data["object_pose"][frames[0], :2]
    tip = data["tip_pose"][:, :2] - origin
    obj = data["object_pose"].copy()
    obj[:, :2] -= origin
    obj[:, 2] -= obj[frames[0], 2]
    state = obj[frames[:T]]
    state[:, 2] = np.angle(np.exp(1j * state[:, 2]))
    windows = frames[:T, None] - np.arange(W - 1, -1, -1)[None]
    images = np.stack(
        [render_frame(push.shape, obj[f], tip[f], image_size, view) for f in frames[:T]]
    )
    return {
        "image": images,
        "action": np.diff(tip[frames], axis=0),
        "state": state,
        "proprio": tip[windows],
        "force_torque": data["ft_wrench"][windows],
    }


class MITPushingDataModule(EpisodeDataModule):
    """The MIT pushing dataset's pushes as 48-frame multimodal episodes (``ssm.mit_pushing``).

    Built once from ``root`` and cached (the files' names and sizes are part of the cache key).

    Args:
        root: folder with the dataset's push files (``.h5``, or the zip archives as downloaded),
            searched recursively.
        cache_dir: dataset cache folder (injected).
        seed: run seed (injected); with ``data_seed`` None it draws the crops and the split.
        surfaces: surface materials to use (the dissertation: abs, delrin, plywood, pu).
        shapes: objects to use (the dissertation: ellip1, ellip2, ellip3).
        episode_length: frames per episode (48).
        frame_rate: image frames per second (18).
        samples_per_frame: force / proprioceptive samples per frame (10, so 180 Hz).
        image_size: rendered frame side in pixels (64).
        view: side of the square of floor seen, in metres, centred on the object's start.
        min_translation: drop crops in which the object moves less than this (m).
        max_episodes: keep at most this many episodes, a seeded random subset (the
            dissertation's subset: 2,332); None keeps all.
        random_start: crop each push at a seeded random start (False: at its beginning).
        val_fraction: share held out (the dissertation's 10%: 233 of 2,332).
        batch_size: episodes per batch (32).
        train_window: train on random crops of this many frames (None: whole episodes).
        loader_workers: DataLoader worker processes.
        data_seed: seed of the crops, subset and split; None uses the run seed.
    """

    cache_name = "ssm-mit-pushing"
    data_version = "1"

    def __init__(
        self,
        root: str | None = None,
        cache_dir: str = "data/cache",
        seed: int = 0,
        surfaces: Annotated[Sequence[str], MinLen(1)] = ("abs", "delrin", "plywood", "pu"),
        shapes: Annotated[Sequence[str], MinLen(1)] = ("ellip1", "ellip2", "ellip3"),
        episode_length: AtLeastTwo = 48,
        frame_rate: PositiveFloat = 18.0,
        samples_per_frame: PositiveInt = 10,
        image_size: PositiveInt = 64,
        view: PositiveFloat = 0.4,
        min_translation: NonNegativeFloat = 0.0,
        max_episodes: PositiveInt | None = None,
        random_start: bool = True,
        val_fraction: OpenFraction = 0.1,
        batch_size: PositiveInt = 32,
        train_window: AtLeastTwo | None = None,
        loader_workers: NonNegativeInt = 0,
        data_seed: int | None = None,
    ):
        if root is None:
            raise ConfigError(
                "dataset ssm.mit_pushing needs dataset.root: the folder holding the MIT pushing "
                "dataset's push files (.h5, or the zip archives as downloaded)"
            )
        unknown = sorted(set(shapes) - set(SHAPES))
        if unknown:
            raise ConfigError(
                f"dataset.shapes: no outline known for {unknown}; choose from {sorted(SHAPES)}"
            )
        super().__init__(
            cache_dir,
            seed if data_seed is None else data_seed,
            val_fraction,
            batch_size,
            train_window,
            samples_per_frame,
            loader_workers,
        )
        self.root = Path(root).expanduser()
        self.surfaces, self.shapes = list(surfaces), list(shapes)
        self.episode_length, self.frame_rate = episode_length, frame_rate
        self.samples_per_frame, self.image_size, self.view = samples_per_frame, image_size, view
        self.min_translation, self.max_episodes = min_translation, max_episodes
        self.random_start = random_start

    def cache_config(self) -> dict[str, Any]:
        """The selection, the episode layout, the seed and the files themselves."""
        if not self.root.is_dir():
            raise ConfigError(
                f"dataset.root={self.root} is not a folder; download the MIT pushing dataset "
                "and set dataset.root to the folder holding its .h5 files or zip archives"
            )
        files = sorted(
            (str(p.relative_to(self.root)), p.stat().st_size)
            for p in self.root.rglob("*")
            if p.suffix in (".h5", ".zip") and p.is_file()
        )
        return {
            "root": str(self.root.resolve()),
            "files": files,
            "surfaces": self.surfaces,
            "shapes": self.shapes,
            "episode_length": self.episode_length,
            "frame_rate": self.frame_rate,
            "samples_per_frame": self.samples_per_frame,
            "image_size": self.image_size,
            "view": self.view,
            "min_translation": self.min_translation,
            "max_episodes": self.max_episodes,
            "random_start": self.random_start,
            "seed": self.seed,
        }

    def build_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Read every selected push, crop, render; then the seeded subset."""
        from tqdm.auto import tqdm

        episodes, names, skipped = [], [], 0
        T = self.episode_length
        pushes = read_pushes(self.root, self.surfaces, self.shapes)
        for i, push in enumerate(tqdm(pushes, desc="MIT pushes", unit="push")):
            rng = np.random.default_rng([self.seed, i]) if self.random_start else None
            episode = episode_from_push(
                push, T, self.samples_per_frame, self.frame_rate, self.image_size, self.view, rng
            )
            if episode is None or _travel(episode) < self.min_translation:
                skipped += 1
                continue
            episodes.append(episode)
            names.append(push.name)
        if not episodes:
            raise ConfigError(
                f"dataset ssm.mit_pushing: none of the pushes under {self.root} is long enough "
                f"for {T} frames at {self.frame_rate} Hz (or moves the object "
                f"{self.min_translation} m); lower dataset.episode_length or min_translation"
            )
        order = np.arange(len(episodes))
        if self.max_episodes is not None and self.max_episodes < len(episodes):
            rng = np.random.default_rng([self.seed, len(episodes)])
            order = np.sort(rng.choice(len(episodes), self.max_episodes, replace=False))
        arrays = {k: np.stack([episodes[i][k] for i in order]) for k in episodes[0]}
        meta = {
            "state_names": STATE_NAMES,
            "action_shape": [2],
            "pushes": [names[i] for i in order],
            "skipped": skipped,
        }
        return arrays, meta


def _travel(episode: dict[str, np.ndarray]) -> float:
    """How far the object gets from where the episode starts (m)."""
    return float(np.linalg.norm(episode["state"][:, :2], axis=1).max())
