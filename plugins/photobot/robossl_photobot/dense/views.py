"""Multi-view RGB-D renders of random studio scenes (``photobot.views``): what the dense
descriptors train on.

Each scene is a random catalogue scene (``make_studio(scene=None)``: random objects, often a
posed mannequin), never one of the presets of Fig 6.7 the evaluators use, and seeded from
``render_seed`` (the evaluators draw their scenes from the run's ``pairs`` stream). The arm
moves the camera to ``views_per_scene`` poses around home, up to ``offset_m`` away and turned
up to ``angle_deg``; each view keeps its RGB, depth and the camera pose the arm's kinematics
report after the move (whether or not the target was reached: the pose is what the arm
measured). Nothing else is stored: no segmentation, no object identity.

Renders are built once into the dataset cache. A training batch is ``batch_size`` pairs of
two views of one scene, drawn with replacement by a generator seeded from the run seed that
carries on across epochs and a resume (its state is in the checkpoint); each pair carries the
seed its pixel pairs are sampled with. Validation pairs come from held-out scenes
(``render_seed + 1``), the same pairs and pixels at every validation.

With ``cross_instance_pairs`` the batches also hold pairs of views of *two* scenes of one
random spec, matched by the simulator's object frames (:mod:`.cross_instance`): privileged
supervision, off by default, with the subject masks that train the saliency head.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from robossl.cache import get_or_build
from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveInt, Probability
from robossl_photobot.dense.pairs import PixelPairs, sample_pixel_pairs, with_non_matches

__all__ = ["MultiViewRenders", "SceneViews", "near_pose", "render_scene_views"]

#: bump when render_scene_views' output changes, so cached renders are rebuilt
_VIEWS_VERSION = "1"


@dataclass(frozen=True)
class SceneViews:
    """Views of scenes: ``rgb (S, V, H, W, 3)`` uint8, ``depth (S, V, H, W)`` metres,
    ``poses (S, V, 4, 4)`` ``T_world_camera`` and the camera's ``K (3, 3)``."""

    rgb: np.ndarray
    depth: np.ndarray
    poses: np.ndarray
    K: np.ndarray

    @classmethod
    def load(cls, path: Path) -> SceneViews:
        with np.load(path) as data:
            return cls(data["rgb"], data["depth"], data["poses"], data["K"])

    def save(self, path: Path) -> None:
        np.savez(path, rgb=self.rgb, depth=self.depth, poses=self.poses, K=self.K)


def render_scene_views(
    num_scenes: int,
    views_per_scene: int,
    seed: int,
    image_size: int = 96,
    width: int = 128,
    offset_m: float = 0.15,
    angle_deg: float = 15.0,
    ik_samples: int = 8,
) -> SceneViews:
    """Render ``num_scenes`` random scenes from ``views_per_scene`` arm poses each (the
    first at home)."""
    from robossl_photobot.studio import make_studio

    gen = np.random.default_rng(seed)
    rgb, depth, poses = [], [], []
    K = None
    for _ in range(num_scenes):
        env = make_studio(image_size, int(gen.integers(2**31)), width=width, ik_samples=ik_samples)
        env.reset()
        task, physics = env.task, env.physics
        K = task.intrinsics()
        home = task.camera_pose(physics)
        views = []
        for index in range(views_per_scene):
            if index:
                task.move_camera(physics, near_pose(home, gen, offset_m, angle_deg))
            views.append(task.view(physics))
        rgb.append([v.rgb for v in views])
        depth.append([v.depth for v in views])
        poses.append([v.T_world_camera for v in views])
    return SceneViews(
        np.asarray(rgb, np.uint8), np.asarray(depth, np.float32), np.asarray(poses), K
    )


def near_pose(home: np.ndarray, gen: np.random.Generator, offset_m: float, angle_deg: float):
    """A pose up to ``offset_m`` and ``angle_deg`` from ``home``, uniform in both."""
    direction = gen.normal(size=3)
    axis = gen.normal(size=3)
    pose = home.copy()
    pose[:3, 3] += offset_m * gen.uniform() * direction / np.linalg.norm(direction)
    angle = np.deg2rad(angle_deg) * gen.uniform()
    pose[:3, :3] = home[:3, :3] @ cv2.Rodrigues(angle * axis / np.linalg.norm(axis))[0]
    return pose


class _ViewPairs(Dataset):
    """Item ``(scene, i, j, seed)``: views i and j of a scene as ``(3, H, W)`` floats in
    [0, 1] and their pixel pairs sampled with ``seed``."""

    def __init__(self, views: SceneViews, matches: int, non_matches_per_match: int):
        self.views = views
        self.images = torch.from_numpy(views.rgb).permute(0, 1, 4, 2, 3)
        self.matches, self.non_matches = matches, non_matches_per_match

    def __len__(self) -> int:
        return len(self.views.rgb)

    def __getitem__(self, item: tuple[int, int, int, int]) -> dict[str, Any]:
        scene, i, j, seed = item
        v = self.views
        pairs = sample_pixel_pairs(
            v.depth[scene, i],
            v.poses[scene, i],
            v.depth[scene, j],
            v.poses[scene, j],
            v.K,
            np.random.default_rng(seed),
            self.matches,
            self.non_matches,
        )
        return {
            "image_a": self.images[scene, i].float() / 255.0,
            "image_b": self.images[scene, j].float() / 255.0,
            "pairs": pairs,
            "masks": None,
        }


class _CrossPairs(Dataset):
    """Item ``(pair, i, j, seed)``: view i of a pair's scene a and view j of its scene b
    (swapped when ``seed`` is odd, so either scene is the first), their true matches, the
    non-matches drawn with ``seed`` and both views' subject masks."""

    def __init__(self, views, non_matches_per_match: int):
        self.views = views
        self.images = [
            torch.from_numpy(side.rgb).permute(0, 1, 4, 2, 3) for side in (views.a, views.b)
        ]
        self.non_matches = non_matches_per_match

    def __len__(self) -> int:
        return len(self.views.masks)

    def __getitem__(self, item: tuple[int, int, int, int]) -> dict[str, Any]:
        pair, i, j, seed = item
        v = self.views
        found = v.match_a[pair, i, j] >= 0
        match = [v.match_a[pair, i, j][found].astype(np.int64), v.match_b[pair, i, j][found]]
        sides, views = [0, 1], [i, j]
        if seed % 2:
            sides, views, match = sides[::-1], views[::-1], match[::-1]
        gen = np.random.default_rng(seed)
        pairs = with_non_matches(
            match[0], match[1].astype(np.int64), v.masks.shape[-2:], gen, self.non_matches
        )
        (sa, wa), (sb, wb) = zip(sides, views, strict=True)
        return {
            "image_a": self.images[sa][pair, wa].float() / 255.0,
            "image_b": self.images[sb][pair, wb].float() / 255.0,
            "pairs": pairs,
            "masks": torch.from_numpy(np.stack([v.masks[pair, sa, wa], v.masks[pair, sb, wb]])),
        }


class _Kinds(Dataset):
    """Item ``(kind, ...)``: kind 0 an item of the within-scene pairs, 1 of the cross-instance
    pairs."""

    def __init__(self, within: _ViewPairs, cross: _CrossPairs | None):
        self.kinds = (within, cross)

    def __len__(self) -> int:
        return sum(len(k) for k in self.kinds if k is not None)

    def __getitem__(self, item: tuple[int, ...]) -> dict[str, Any]:
        kind, *rest = item
        return {**self.kinds[kind][tuple(rest)], "kind": kind}


def _collate(items: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "image_a": torch.stack([x["image_a"] for x in items]),
        "image_b": torch.stack([x["image_b"] for x in items]),
        "pairs": [_as_tensors(x["pairs"]) for x in items],
        "masks": [x["masks"] for x in items],
        "kind": [x["kind"] for x in items],
    }


def _as_tensors(pairs: PixelPairs) -> tuple[torch.Tensor, ...]:
    """``(match_a, match_b, non_a, non_b)`` as tensors (Lightning moves tuples, not
    frozen dataclasses, to the device)."""
    return tuple(torch.from_numpy(np.asarray(p)) for p in vars(pairs).values())


class _Draws(Sampler[list[tuple[int, ...]]]):
    """``batches`` batches of ``batch_size`` items ``(kind, scene, i, j, seed)``: pairs of
    distinct views of one scene (kind 0) or, a ``cross_share`` of them, views of a
    cross-instance pair's two scenes (kind 1, among ``cross_pairs``)."""

    def __init__(
        self,
        scenes: int,
        views: int,
        batch_size: int,
        batches: int,
        generator,
        cross_pairs: int = 0,
        cross_share: float = 0.0,
    ):
        self.scenes, self.views = scenes, views
        self.batch_size, self.batches, self.generator = batch_size, batches, generator
        self.cross_pairs, self.cross_share = cross_pairs, cross_share

    def __len__(self) -> int:
        return self.batches

    def __iter__(self) -> Iterator[list[tuple[int, ...]]]:
        for _ in range(self.batches):
            yield [self._draw() for _ in range(self.batch_size)]

    def _draw(self) -> tuple[int, ...]:
        g = self.generator
        if self.cross_pairs and float(torch.rand((), generator=g)) < self.cross_share:
            pair = int(torch.randint(self.cross_pairs, (1,), generator=g))
            i, j = torch.randint(self.views, (2,), generator=g).tolist()
            return 1, pair, i, j, int(torch.randint(2**31, (1,), generator=g))
        scene = int(torch.randint(self.scenes, (1,), generator=g))
        i, j = torch.randperm(self.views, generator=g)[:2].tolist()
        return 0, scene, i, j, int(torch.randint(2**31, (1,), generator=g))


class MultiViewRenders(L.LightningDataModule):
    """Pairs of views of random scenes with their pixel correspondences, cached renders.

    Args:
        num_scenes: training scenes.
        views_per_scene: arm poses per scene (the first at home).
        image_size, width: render height and width, px (the evaluators': 96 x 128).
        offset_m, angle_deg: how far from home the other views are.
        batch_size: view pairs per step.
        batches_per_epoch: steps between validations (and checkpoints).
        matches, non_matches_per_match: pixel pairs per view pair.
        val_scenes: held-out scenes (``render_seed + 1``) for the validation metrics.
        cross_instance_pairs: PRIVILEGED: pairs of scenes matched by the simulator's object
            frames (:mod:`.cross_instance`), 0 for none (the self-supervised default); as many
            again as ``val_scenes`` are held out for ``val/cross_match_error_px``.
        cross_instance_share: the share of a batch drawn from them.
        render_seed: seed of the training scenes (None: 1000 + the run seed).
        cache_dir: the dataset cache (injected).
        seed: the run seed (injected); seeds the draws.
    """

    def __init__(
        self,
        num_scenes: PositiveInt = 60,
        views_per_scene: PositiveInt = 5,
        image_size: PositiveInt = 96,
        width: PositiveInt = 128,
        offset_m: NonNegativeFloat = 0.15,
        angle_deg: NonNegativeFloat = 15.0,
        batch_size: PositiveInt = 4,
        batches_per_epoch: PositiveInt = 50,
        matches: PositiveInt = 1024,
        non_matches_per_match: PositiveInt = 16,
        val_scenes: PositiveInt = 8,
        cross_instance_pairs: NonNegativeInt = 0,
        cross_instance_share: Probability = 0.5,
        render_seed: int | None = None,
        cache_dir: str | None = None,
        seed: int = 0,
    ):
        super().__init__()
        if cache_dir is None:
            raise ConfigError(
                "photobot.views needs a cache folder for its renders; run it through robossl "
                "(paths.cache_dir) or pass cache_dir=<folder>."
            )
        if views_per_scene < 2:
            raise ConfigError(
                f"`dataset.views_per_scene={views_per_scene}`: a pair needs two views of a "
                "scene; set it to 2 or more."
            )
        self.num_scenes, self.views_per_scene = num_scenes, views_per_scene
        self.image_size, self.width = image_size, width
        self.offset_m, self.angle_deg = offset_m, angle_deg
        self.batch_size, self.batches_per_epoch = batch_size, batches_per_epoch
        self.matches, self.non_matches = matches, non_matches_per_match
        self.val_scenes = val_scenes
        self.cross_pairs, self.cross_share = cross_instance_pairs, cross_instance_share
        self.render_seed = 1000 + seed if render_seed is None else render_seed
        self.cache_dir = cache_dir
        self.draws = torch.Generator().manual_seed(seed + 1)
        self.train: _Kinds | None = None
        self.val: _Kinds | None = None

    def _renders(self, scenes: int, seed: int, cross: bool = False) -> Path:
        """The cached renders of ``scenes`` scenes (``cross``: of as many cross-instance
        pairs, with their true matches), built on first use."""
        config = {
            "num_scenes": scenes,
            "views_per_scene": self.views_per_scene,
            "image_size": self.image_size,
            "width": self.width,
            "offset_m": self.offset_m,
            "angle_deg": self.angle_deg,
            "seed": seed,
        }
        if cross:
            config["matches"] = self.matches

        def build(folder: Path) -> None:
            from robossl_photobot.dense.cross_instance import render_cross_instance

            sizes = (self.image_size, self.width, self.offset_m, self.angle_deg)
            if cross:
                found = render_cross_instance(
                    scenes, self.views_per_scene, seed, *sizes, self.matches
                )
                found.save(folder / "pairs.npz")
            else:
                render_scene_views(scenes, self.views_per_scene, seed, *sizes).save(
                    folder / "views.npz"
                )

        kind = "photobot-cross-instance" if cross else "photobot-views"
        return get_or_build(self.cache_dir, kind, config, _VIEWS_VERSION, build)

    def prepare_data(self) -> None:
        """Render (or find in the cache) the training and validation scenes."""
        self._renders(self.num_scenes, self.render_seed)
        self._renders(self.val_scenes, self.render_seed + 1)
        if self.cross_pairs:
            self._renders(self.cross_pairs, self.render_seed, cross=True)
            self._renders(self.val_scenes, self.render_seed + 1, cross=True)

    def setup(self, stage: str | None = None) -> None:
        if self.train is None:
            from robossl_photobot.dense.cross_instance import CrossInstanceViews

            for name, scenes, pairs, seed in (
                ("train", self.num_scenes, self.cross_pairs, self.render_seed),
                ("val", self.val_scenes, self.val_scenes, self.render_seed + 1),
            ):
                views = SceneViews.load(self._renders(scenes, seed) / "views.npz")
                cross = None
                if self.cross_pairs:
                    found = CrossInstanceViews.load(
                        self._renders(pairs, seed, cross=True) / "pairs.npz"
                    )
                    cross = _CrossPairs(found, self.non_matches)
                within = _ViewPairs(views, self.matches, self.non_matches)
                setattr(self, name, _Kinds(within, cross))

    def train_dataloader(self) -> DataLoader:
        draws = _Draws(
            self.num_scenes,
            self.views_per_scene,
            self.batch_size,
            self.batches_per_epoch,
            self.draws,
            self.cross_pairs,
            self.cross_share,
        )
        return DataLoader(self.train, batch_sampler=draws, collate_fn=_collate)

    def val_dataloader(self) -> DataLoader:
        views = self.views_per_scene
        items = [(0, s, 0, 1 + s % (views - 1), s) for s in range(self.val_scenes)]
        if self.cross_pairs:
            items += [(1, s, 0, s % views, 2 * s) for s in range(self.val_scenes)]
        return DataLoader(_Fixed(self.val, items), batch_size=self.batch_size, collate_fn=_collate)

    def state_dict(self) -> dict[str, Any]:
        """The draws' generator, so a resumed run draws the pairs it would have."""
        return {"draws": self.draws.get_state()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.draws.set_state(state_dict["draws"])


class _Fixed(Dataset):
    """The given items of a :class:`_Kinds`, in order (the validation pairs)."""

    def __init__(self, pairs: _Kinds, items: list[tuple[int, ...]]):
        self.pairs, self.items = pairs, items

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> dict[str, Any]:
        return self.pairs[self.items[index]]
