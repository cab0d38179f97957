"""Studio renders as a training set (``photobot.renders``): what DINO trains on.

The renders are generated galleries (:func:`~robossl_photobot.gallery.generate_gallery`,
seeded), built once into the dataset cache and shared by every run that asks for the same
ones, so sweeping training options never re-renders. Training batches are drawn with
replacement, one draw per step from a generator seeded by the run seed + 1 that carries on
across epochs (and across a resume: its state is in the checkpoint); an "epoch" is
``num_images // batch_size`` steps, which sets how often the runner validates and saves.
Validation renders are another gallery (``render_seed + 1``), held out from training.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from robossl.cache import get_or_build
from robossl.errors import ConfigError
from robossl.validation import PositiveInt

__all__ = ["StudioRenders"]

#: bump when generate_gallery's output changes, so cached renders are rebuilt
_RENDERS_VERSION = "1"


class _Images(Dataset):
    """RGB renders ``(N, H, W, 3)`` uint8, served as ``(3, H, W)`` floats in [0, 1]."""

    def __init__(self, rgb: np.ndarray):
        self.images = torch.from_numpy(np.ascontiguousarray(rgb)).permute(0, 3, 1, 2)
        self.images = self.images.float() / 255.0

    def __len__(self) -> int:
        return len(self.images)

    def __getitem__(self, index: int) -> torch.Tensor:
        return self.images[index]


class _Draws(Sampler[list[int]]):
    """``batches`` batches per epoch of ``batch_size`` indices drawn with replacement."""

    def __init__(self, size: int, batch_size: int, batches: int, generator: torch.Generator):
        self.size, self.batch_size, self.batches = size, batch_size, batches
        self.generator = generator

    def __len__(self) -> int:
        return self.batches

    def __iter__(self) -> Iterator[list[int]]:
        for _ in range(self.batches):
            yield torch.randint(self.size, (self.batch_size,), generator=self.generator).tolist()


class StudioRenders(L.LightningDataModule):
    """Studio renders for self-supervised training, cached; held-out renders to validate.

    Args:
        num_images: training renders.
        image_size: render height (and width unless ``width`` is given), px.
        width: render width, px.
        batch_size: images per step (at most ``num_images``).
        val_images: held-out renders the validation loss is measured on.
        render_seed: seed of the training gallery (None: the run seed).
        cache_dir: the dataset cache (injected).
        seed: the run seed (injected); seeds the draws.
    """

    def __init__(
        self,
        num_images: PositiveInt = 240,
        image_size: PositiveInt = 64,
        width: PositiveInt | None = None,
        batch_size: PositiveInt = 16,
        val_images: PositiveInt = 8,
        render_seed: int | None = None,
        cache_dir: str | None = None,
        seed: int = 0,
    ):
        super().__init__()
        if cache_dir is None:
            raise ConfigError(
                "photobot.renders needs a cache folder for its renders; run it through robossl "
                "(paths.cache_dir) or pass cache_dir=<folder>."
            )
        self.num_images, self.image_size = num_images, image_size
        self.width = width or image_size
        self.batch_size = min(batch_size, num_images)
        self.val_images = val_images
        self.render_seed = seed if render_seed is None else render_seed
        self.cache_dir = cache_dir
        self.draws = torch.Generator().manual_seed(seed + 1)
        self.train: _Images | None = None
        self.val: _Images | None = None

    def _gallery(self, num_images: int, seed: int) -> Path:
        from robossl_photobot.gallery import generate_gallery

        config = {
            "num_images": num_images,
            "image_size": self.image_size,
            "width": self.width,
            "seed": seed,
        }

        def build(folder: Path) -> None:
            generate_gallery(folder, num_images, self.image_size, seed, width=self.width)

        return get_or_build(self.cache_dir, "photobot-renders", config, _RENDERS_VERSION, build)

    def prepare_data(self) -> None:
        """Render (or find in the cache) the training and validation galleries."""
        self._gallery(self.num_images, self.render_seed)
        self._gallery(self.val_images, self.render_seed + 1)

    def setup(self, stage: str | None = None) -> None:
        from robossl_photobot.gallery import Gallery

        if self.train is None:
            for name, count, seed in (
                ("train", self.num_images, self.render_seed),
                ("val", self.val_images, self.render_seed + 1),
            ):
                rgb = np.stack([image.rgb() for image in Gallery(self._gallery(count, seed))])
                setattr(self, name, _Images(rgb))

    def train_dataloader(self) -> DataLoader:
        batches = max(1, self.num_images // self.batch_size)
        draws = _Draws(len(self.train), self.batch_size, batches, self.draws)
        return DataLoader(self.train, batch_sampler=draws)

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.val, batch_size=self.batch_size)

    def state_dict(self) -> dict[str, Any]:
        """The draws' generator, so a resumed run draws the batches it would have."""
        return {"draws": self.draws.get_state()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.draws.set_state(state_dict["draws"])
