"""DINO training of a small ViT as a robossl model (``photobot.dino``), run by the runner.

``robossl experiment=photobot/dino`` trains it on studio renders
(:class:`~robossl_photobot.renders.StudioRenders`) with the objective of :mod:`.dino`: each
optimiser step draws multi-crops of one batch, the student (ViT + head) predicts the
centred, sharpened teacher across crops, AdamW steps with DINO's warm-up + cosine learning
rate and a gradient-norm clip at 3, and the teacher follows as an EMA whose momentum rises
to 1. The schedules span the run's optimiser steps (``trainer.max_steps``). The runner
gives checkpoints, ``ckpt=last`` resume, TensorBoard and the validation loss; the
teacher's backbone in ``checkpoints/last.ckpt`` is what ``dino_weights=<path>`` of the
correspondence evaluators reads (:func:`robossl_photobot.vit.load_checkpoint`).
"""

from __future__ import annotations

import copy
from typing import Any

import lightning as L
import torch
from torch import Tensor, nn

from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt
from robossl_photobot.dino import DinoHead, DinoLoss, learning_rate, multi_crop, teacher_momentum
from robossl_photobot.vit import VARIANTS, build_vit

__all__ = ["DinoModel"]

#: the key of the crop generator's state in a checkpoint (resumed runs draw the same crops)
_CROPS = "photobot_dino_crops"


class DinoModel(L.LightningModule):
    """A ViT student and its EMA teacher, trained with DINO on batches of RGB images.

    Args:
        variant: ViT size (:data:`robossl_photobot.vit.VARIANTS`; ``tiny`` fits a CPU).
        out_dim: outputs of the projection head (DINO's K).
        lr: peak learning rate (AdamW).
        weight_decay: AdamW weight decay.
        momentum: the teacher's EMA momentum at the first step (it rises to 1).
        warmup: share of the steps over which the learning rate warms up.
        global_size, local_size: side of the global and local crops, px.
        local_crops: local crops per image (the two global crops come on top).
        global_scale, local_scale: ``(min, max)`` area share of the image a crop covers.
        hue: hue jitter, share of +-180 degrees (0: none).
        teacher_temp: the teacher's softmax temperature (sharpening).
        seed: the run seed (injected); seeds the crops.
    """

    def __init__(
        self,
        variant: str = "tiny",
        out_dim: PositiveInt = 256,
        lr: PositiveFloat = 1e-4,
        weight_decay: NonNegativeFloat = 0.04,
        momentum: float = 0.996,
        warmup: NonNegativeFloat = 0.1,
        global_size: PositiveInt = 64,
        local_size: PositiveInt = 32,
        local_crops: NonNegativeInt = 4,
        global_scale: tuple[float, float] = (0.4, 1.0),
        local_scale: tuple[float, float] = (0.05, 0.4),
        hue: NonNegativeFloat = 0.0,
        teacher_temp: float = 0.04,
        seed: int = 0,
    ):
        super().__init__()
        _check(variant, momentum, warmup, global_scale, local_scale, hue, teacher_temp)
        self.save_hyperparameters()
        backbone = build_vit(variant)
        self.student = nn.ModuleDict(
            {"backbone": backbone, "head": DinoHead(backbone.config.embed_dim, out_dim)}
        )
        self.teacher = copy.deepcopy(self.student).requires_grad_(False)
        self.loss = DinoLoss(out_dim, teacher_temp=teacher_temp)
        self.crops = torch.Generator().manual_seed(seed)
        self._val_crops = torch.Generator()  # reseeded at each validation

    def _multi_crop(self, images: Tensor, gen: torch.Generator) -> list[Tensor]:
        h = self.hparams
        crops = multi_crop(
            images.cpu(),
            gen,
            h.global_size,
            h.local_size,
            h.local_crops,
            tuple(h.global_scale),
            tuple(h.local_scale),
            h.hue,
        )
        return [crop.to(images.device) for crop in crops]

    def _logits(self, net: nn.ModuleDict, crops: list[Tensor]) -> list[Tensor]:
        return [net["head"](net["backbone"](crop)) for crop in crops]

    def _loss(self, images: Tensor, gen: torch.Generator, update: bool) -> Tensor:
        crops = self._multi_crop(images, gen)
        with torch.no_grad():
            teacher = self._logits(self.teacher, crops[:2])
        return self.loss(self._logits(self.student, crops), teacher, update=update)

    def _log_loss(self, stage: str, loss: Tensor, batch_size: int) -> None:
        entropy, usage = self.loss.stats
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=batch_size)
        self.log(f"{stage}/teacher_entropy", entropy, batch_size=batch_size)
        self.log(f"{stage}/teacher_usage", usage, batch_size=batch_size)

    def training_step(self, batch: Tensor, batch_idx: int) -> Tensor:
        """The DINO loss of the student on one batch's multi-crops ``(B, 3, H, W)`` in [0, 1]."""
        loss = self._loss(batch, self.crops, update=True)
        self._log_loss("train", loss, len(batch))
        return loss

    def on_validation_epoch_start(self) -> None:
        self._val_crops.manual_seed(self.hparams.seed + 1)

    def validation_step(self, batch: Tensor, batch_idx: int) -> None:
        """The same loss on held-out renders, the same crops at every validation."""
        loss = self._loss(batch, self._val_crops, update=False)
        self._log_loss("val", loss, len(batch))

    def total_steps(self) -> int:
        """The optimiser steps of the run, over which both schedules run."""
        steps = self.trainer.estimated_stepping_batches
        if not 0 < steps < float("inf"):
            raise ConfigError(
                "photobot.dino's schedules need a finite run: set `trainer.max_steps` (or "
                "`trainer.max_epochs`)."
            )
        return int(steps)

    def optimizer_step(self, epoch: int, batch_idx: int, optimizer: Any, closure: Any) -> None:
        """Set the step's learning rate, step the student, then move the teacher (EMA)."""
        h, step, total = self.hparams, self.global_step, self.total_steps()
        lr = learning_rate(step, total, h.lr, h.warmup)
        for group in optimizer.param_groups:
            group["lr"] = lr
        self.log("train/lr", lr)
        super().optimizer_step(epoch, batch_idx, optimizer, closure)
        momentum = teacher_momentum(step, total, h.momentum)
        with torch.no_grad():
            for t, s in zip(self.teacher.parameters(), self.student.parameters(), strict=True):
                t.mul_(momentum).add_(s.detach(), alpha=1 - momentum)

    def on_before_optimizer_step(self, optimizer: Any) -> None:
        """Clip the student's gradient norm at 3, as DINO does."""
        nn.utils.clip_grad_norm_(self.student.parameters(), 3.0)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        """AdamW over the student only; the teacher has no gradients."""
        h = self.hparams
        return torch.optim.AdamW(self.student.parameters(), lr=h.lr, weight_decay=h.weight_decay)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint[_CROPS] = self.crops.get_state()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        if _CROPS in checkpoint:
            self.crops.set_state(checkpoint[_CROPS])


def _check(variant, momentum, warmup, global_scale, local_scale, hue, teacher_temp) -> None:
    """The relations the annotations cannot say, each naming its ``model.*`` key."""
    if variant not in VARIANTS:
        raise ConfigError(f"`model.variant={variant}`: choose one of {sorted(VARIANTS)}")
    if not 0 < momentum < 1:
        raise ConfigError(f"`model.momentum={momentum}`: need an EMA momentum in (0, 1)")
    if not 0 <= warmup <= 1:
        raise ConfigError(f"`model.warmup={warmup}`: need a share of the steps in [0, 1]")
    if not 0 < teacher_temp < 1:
        raise ConfigError(f"`model.teacher_temp={teacher_temp}`: need a temperature in (0, 1)")
    if hue > 1:
        raise ConfigError(f"`model.hue={hue}`: need a share of +-180 degrees in [0, 1]")
    for key, (low, high) in (("global_scale", global_scale), ("local_scale", local_scale)):
        if not 0 < low <= high <= 1:
            raise ConfigError(f"`model.{key}=[{low}, {high}]`: need 0 < min <= max <= 1")
