"""``photobot.dense``: dense descriptors trained from the robot's own views, run by the runner.

``robossl experiment=photobot/dense`` trains a :class:`~.net.DescriptorNet` on pairs of views
of one scene (:class:`~.views.MultiViewRenders`) with the pixelwise contrastive loss of
:mod:`.loss`: matches from depth and the arm's camera poses, no labels. Each view of a pair
gets its own colour jitter (hue turns up to ``hue`` x 180 degrees): a match must then hold
across colours, which is what separates two scenes of one preset (object instances and
colours change wholesale). Validation logs the loss on held-out scenes and the median pixel
error of the descriptors' nearest neighbour for true matches (``val/match_error_px``, the
metric Dense Object Nets reports). ``checkpoints/last.ckpt`` is what the dense matcher reads
(``dense_weights=<path>``, :mod:`.matcher`).

With ``saliency_weight`` the network also learns which pixels are on a subject, from the
subject masks of the privileged cross-instance pairs (binary cross-entropy), and
``val/cross_match_error_px`` is the match error across two scenes of one spec.
"""

from __future__ import annotations

from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor

from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, PositiveFloat, PositiveInt
from robossl_photobot.dense.loss import pixelwise_contrastive_loss
from robossl_photobot.dense.matcher import PRIVILEGED
from robossl_photobot.dense.net import DescriptorNet
from robossl_photobot.dino import jitter_colour

__all__ = ["DenseModel"]

#: the key of the colour-jitter generator's state in a checkpoint
_JITTER = "photobot_dense_jitter"


class DenseModel(L.LightningModule):
    """A descriptor network trained with the pixelwise contrastive loss.

    Args:
        dim: descriptor dimension.
        width: channels of the network's first level.
        margin: the distance non-matches are pushed to.
        non_match_weight: weight of the non-match term.
        hue: hue jitter per view, share of +-180 degrees (0: none).
        lr: peak Adam learning rate (cosine decay to 1 % over the run).
        weight_decay: AdamW weight decay.
        saliency_weight: weight of the saliency head's loss (0: no head). The head learns
            from subject masks, which only the privileged cross-instance pairs carry
            (``dataset.cross_instance_pairs``).
        seed: the run seed (injected); seeds the jitter.
    """

    def __init__(
        self,
        dim: PositiveInt = 16,
        width: PositiveInt = 32,
        margin: PositiveFloat = 0.5,
        non_match_weight: NonNegativeFloat = 1.0,
        hue: NonNegativeFloat = 1.0,
        lr: PositiveFloat = 1e-3,
        weight_decay: NonNegativeFloat = 1e-4,
        saliency_weight: NonNegativeFloat = 0.0,
        seed: int = 0,
    ):
        super().__init__()
        if hue > 1:
            raise ConfigError(f"`model.hue={hue}`: need a share of +-180 degrees in [0, 1]")
        self.save_hyperparameters()
        self.net = DescriptorNet(dim, width, saliency=saliency_weight > 0)
        self.jitter = torch.Generator().manual_seed(seed)

    def forward(self, images: Tensor) -> Tensor:
        """Descriptors ``(B, dim, H, W)`` of images ``(B, 3, H, W)`` in [0, 1]."""
        return self.net(images)

    def _terms(self, batch: dict[str, Any], jitter: bool):
        a, b = batch["image_a"], batch["image_b"]
        if jitter:
            a = jitter_colour(a, self.jitter, self.hparams.hue)
            b = jitter_colour(b, self.jitter, self.hparams.hue)
        descriptors, saliency = self.net.describe(torch.cat([a, b]))
        count = len(a)
        terms = [
            pixelwise_contrastive_loss(
                descriptors[i],
                descriptors[count + i],
                *pairs,
                margin=self.hparams.margin,
                non_match_weight=self.hparams.non_match_weight,
            )
            for i, pairs in enumerate(batch["pairs"])
        ]
        return descriptors, terms, self._saliency_loss(saliency, batch["masks"], count)

    @staticmethod
    def _saliency_loss(logits: Tensor | None, masks: list, count: int) -> Tensor | None:
        """Binary cross-entropy of the saliency logits on the views that carry a subject
        mask (None without the head or without such a view)."""
        if logits is None:
            return None
        chosen = [(i, m) for i, m in enumerate(masks) if m is not None]
        if not chosen:
            return None
        rows = [logits[i] for i, _ in chosen] + [logits[count + i] for i, _ in chosen]
        targets = [m[0] for _, m in chosen] + [m[1] for _, m in chosen]
        return F.binary_cross_entropy_with_logits(
            torch.stack(rows), torch.stack(targets).to(logits)
        )

    def _log_terms(self, stage: str, terms, saliency: Tensor | None, batch_size: int) -> Tensor:
        loss = torch.stack([t.loss for t in terms]).mean()
        for name in ("match", "non_match", "hard_share"):
            value = torch.stack([getattr(t, name) for t in terms]).mean()
            self.log(f"{stage}/{name}", value, batch_size=batch_size)
        if saliency is not None:
            self.log(f"{stage}/saliency", saliency, batch_size=batch_size)
            loss = loss + self.hparams.saliency_weight * saliency
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=batch_size)
        return loss

    def training_step(self, batch: dict[str, Any], batch_idx: int) -> Tensor:
        """The loss of a batch of view pairs, each view colour-jittered on its own."""
        _, terms, saliency = self._terms(batch, jitter=True)
        return self._log_terms("train", terms, saliency, len(batch["pairs"]))

    def validation_step(self, batch: dict[str, Any], batch_idx: int) -> None:
        """Loss and nearest-neighbour match error on held-out scenes (no jitter): within a
        scene (``val/match_error_px``) and across the cross-instance pairs' two scenes
        (``val/cross_match_error_px``)."""
        descriptors, terms, saliency = self._terms(batch, jitter=False)
        count = len(batch["pairs"])
        self._log_terms("val", terms, saliency, count)
        width = descriptors.shape[-1]
        errors: dict[int, list[Tensor]] = {0: [], 1: []}
        for i, (pairs, kind) in enumerate(zip(batch["pairs"], batch["kind"], strict=True)):
            if not len(pairs[0]):
                continue
            a = descriptors[i].flatten(1)[:, pairs[0][:256]]
            b = descriptors[count + i].flatten(1)
            nearest = torch.cdist(a.T, b.T).argmin(1)
            true = pairs[1][:256]
            du = nearest % width - true % width
            dv = nearest // width - true // width
            errors[kind].append(torch.sqrt((du**2 + dv**2).float()))
        for kind, name in ((0, "val/match_error_px"), (1, "val/cross_match_error_px")):
            if errors[kind]:
                self.log(name, torch.cat(errors[kind]).median(), batch_size=len(errors[kind]))

    def configure_optimizers(self) -> Any:
        """AdamW with a cosine decay over the run's steps (``trainer.max_steps``)."""
        h = self.hparams
        optimizer = torch.optim.AdamW(self.parameters(), lr=h.lr, weight_decay=h.weight_decay)
        steps = self.trainer.estimated_stepping_batches
        if not 0 < steps < float("inf"):
            raise ConfigError(
                "photobot.dense's schedule needs a finite run: set `trainer.max_steps`."
            )
        schedule = torch.optim.lr_scheduler.CosineAnnealingLR(
            optimizer, int(steps), eta_min=h.lr * 0.01
        )
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        """The jitter's state, and whether the datamodule gave privileged pairs: the matcher
        of such weights is reported under its own name (``dense_privileged``)."""
        checkpoint[_JITTER] = self.jitter.get_state()
        datamodule = getattr(self.trainer, "datamodule", None)
        checkpoint[PRIVILEGED] = bool(getattr(datamodule, "cross_pairs", 0))

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        if _JITTER in checkpoint:
            self.jitter.set_state(checkpoint[_JITTER])
