"""DINO self-distillation of a small ViT on the project's own renders (Caron et al., 2021).

The official DINO weights cannot be downloaded here, so the offline descriptor backbone is
trained by the project itself with the same objective, small enough for a CPU:

- **multi-crop**: two global crops and several local crops of each image, with flips and
  colour jitter; the teacher sees only the global crops, the student all of them, so the
  student must predict a whole-image view from a part (local-to-global correspondence);
- **student / teacher**: the same ViT + projection head; the teacher is an exponential
  moving average of the student (no gradients);
- **centering and sharpening** of the teacher's output (subtract a running mean, divide by a
  low temperature) keep the two from collapsing to a constant or a uniform output;
- loss: cross-entropy of the teacher's distribution on one global crop against the
  student's on every other crop.

This module is the objective; :class:`~robossl_photobot.dino_model.DinoModel` is the
LightningModule that the runner trains with it (``robossl experiment=photobot/dino``), and
its teacher's backbone is what :class:`~robossl_photobot.matchers.DinoMatcher` uses,
exactly as it would the official weights.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

__all__ = [
    "DinoHead",
    "DinoLoss",
    "jitter_colour",
    "learning_rate",
    "multi_crop",
    "teacher_momentum",
]

_MEAN = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
_STD = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)


class DinoHead(nn.Module):
    """Projection head: MLP -> bottleneck -> L2 normalise -> weight-normalised linear.

    The last layer's rows are normalised in the forward pass (weight norm with the gain
    fixed at 1, as DINO's ``norm_last_layer``), which stabilises training.
    """

    def __init__(self, in_dim: int, out_dim: int = 1024, hidden: int = 256, bottleneck: int = 64):
        super().__init__()
        self.mlp = nn.Sequential(
            nn.Linear(in_dim, hidden),
            nn.GELU(),
            nn.Linear(hidden, hidden),
            nn.GELU(),
            nn.Linear(hidden, bottleneck),
        )
        self.last = nn.Parameter(torch.randn(out_dim, bottleneck) * 0.02)

    def forward(self, x: Tensor) -> Tensor:
        """Logits ``(B, out_dim)``."""
        return F.linear(F.normalize(self.mlp(x), dim=-1), F.normalize(self.last, dim=-1))


@torch.no_grad()
def _collapse_stats(targets: Tensor) -> tuple[float, float]:
    """``(entropy, usage)`` of the teacher's targets ``(N, K)``: their mean entropy in nats
    and the effective number of outputs the batch uses, ``exp`` of the entropy of the
    batch-mean distribution.

    The two collapses DINO guards against read off directly: a uniform teacher has entropy
    ``log K``, a constant one-hot teacher a usage of 1. A healthy teacher is sharp (low
    entropy) and spread over many outputs (high usage).
    """
    entropy = -(targets * targets.clamp_min(1e-12).log()).sum(-1).mean()
    mean = targets.mean(0)
    usage = torch.exp(-(mean * mean.clamp_min(1e-12).log()).sum())
    return float(entropy), float(usage)


class DinoLoss(nn.Module):
    """Cross-entropy of the centred, sharpened teacher against the student, across crops."""

    def __init__(
        self,
        out_dim: int,
        student_temp: float = 0.1,
        teacher_temp: float = 0.04,
        center_momentum: float = 0.9,
    ):
        super().__init__()
        self.student_temp, self.teacher_temp = student_temp, teacher_temp
        self.center_momentum = center_momentum
        self.register_buffer("center", torch.zeros(1, out_dim))
        self.register_buffer("started", torch.tensor(False))
        self.stats = (float("nan"), float("nan"))

    def forward(self, student: list[Tensor], teacher: list[Tensor], update: bool = True) -> Tensor:
        """``student``: logits per crop (globals first); ``teacher``: logits per global crop.

        ``update`` false (validation) leaves the centre as it is.
        """
        if update and not self.started:  # start the running mean at the first batch's, not 0
            self.center.copy_(torch.cat(teacher).mean(0, keepdim=True))
            self.started.fill_(True)
        targets = [F.softmax((t - self.center) / self.teacher_temp, dim=-1) for t in teacher]
        self.stats = _collapse_stats(torch.cat(targets))
        total, terms = 0.0, 0
        for i, target in enumerate(targets):
            for j, logits in enumerate(student):
                if i == j:
                    continue  # a crop does not predict itself
                total = (
                    total - (target * F.log_softmax(logits / self.student_temp, -1)).sum(-1).mean()
                )
                terms += 1
        if update:
            self._update_center(torch.cat(teacher))
        return total / terms

    @torch.no_grad()
    def _update_center(self, teacher: Tensor) -> None:
        m = self.center_momentum
        self.center.mul_(m).add_(teacher.mean(0, keepdim=True), alpha=1 - m)


# RGB <-> YIQ: hue is the angle of the (I, Q) chroma plane, saturation its length.
_YIQ = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
_RGB = torch.linalg.inv(_YIQ)


def jitter_colour(crops: Tensor, gen: torch.Generator, hue: float = 0.0, p: float = 0.8) -> Tensor:
    """With probability ``p`` per crop: brightness, contrast and saturation x U(0.6, 1.4)
    and a hue turn of U(-180, 180) x ``hue`` degrees; then grey with probability 0.2.

    Hue turns (up to the full circle) because a studio scene's walls, table and object
    instances change colour wholesale from one scene to the next, and what stays is shape
    and layout. Off by default: within the CPU budget they leave the teacher near uniform
    (plugins/photobot/docs/results.md, the training tries).
    """
    b = crops.shape[0]
    u = torch.rand(b, 6, generator=gen)
    on = (u[:, 0] < p).float()
    brightness = 1 + on * 0.4 * (2 * u[:, 1] - 1)
    contrast = 1 + on * 0.4 * (2 * u[:, 2] - 1)
    saturation = 1 + on * 0.4 * (2 * u[:, 3] - 1)
    angle = on * hue * math.pi * (2 * u[:, 4] - 1)
    yiq = torch.einsum("ij,bjhw->bihw", _YIQ, crops * brightness.view(b, 1, 1, 1))
    luma = yiq[:, :1]
    mean = luma.mean((2, 3), keepdim=True)
    luma = (luma - mean) * contrast.view(b, 1, 1, 1) + mean
    cos, sin = torch.cos(angle).view(b, 1, 1), torch.sin(angle).view(b, 1, 1)
    i, q = yiq[:, 1], yiq[:, 2]
    s = saturation.view(b, 1, 1)
    chroma = torch.stack([s * (cos * i - sin * q), s * (sin * i + cos * q)], dim=1)
    gray = (u[:, 5] < 0.2).view(b, 1, 1, 1)
    chroma = torch.where(gray, torch.zeros_like(chroma), chroma)
    rgb = torch.einsum("ij,bjhw->bihw", _RGB, torch.cat([luma, chroma], dim=1))
    return rgb.clamp(0, 1)


def _crop(
    images: Tensor, size: int, scale: tuple[float, float], gen: torch.Generator, hue: float
) -> Tensor:
    """Random resized crops (area share in ``scale``, aspect 3/4..4/3), flips, colour jitter."""
    b, _, h, w = images.shape
    u = torch.rand(b, 5, generator=gen)
    area = scale[0] + (scale[1] - scale[0]) * u[:, 0]
    aspect = torch.exp(math.log(3 / 4) + math.log(16 / 9) * u[:, 1]) * h / w  # square in px
    cw = torch.sqrt(area * aspect).clamp(max=1.0)  # crop size as a share of the image
    ch = torch.sqrt(area / aspect).clamp(max=1.0)
    cx = (u[:, 2] * (1 - cw) + cw / 2) * 2 - 1  # centre in [-1, 1]
    cy = (u[:, 3] * (1 - ch) + ch / 2) * 2 - 1
    flip = torch.where(u[:, 4] < 0.5, -1.0, 1.0)
    theta = torch.zeros(b, 2, 3)
    theta[:, 0, 0], theta[:, 0, 2] = cw * flip, cx
    theta[:, 1, 1], theta[:, 1, 2] = ch, cy
    grid = F.affine_grid(theta, (b, 3, size, size), align_corners=False)
    crops = F.grid_sample(images, grid, mode="bilinear", align_corners=False)
    return (jitter_colour(crops, gen, hue) - _MEAN) / _STD


def multi_crop(
    images: Tensor,
    gen: torch.Generator,
    global_size: int,
    local_size: int,
    local_crops: int,
    global_scale: tuple[float, float] = (0.4, 1.0),
    local_scale: tuple[float, float] = (0.05, 0.4),
    hue: float = 0.0,
) -> list[Tensor]:
    """Two global crops (``global_scale`` of the area) then ``local_crops`` local ones,
    colour-jittered with hue turns up to ``hue`` x 180 degrees.

    ``images``: ``(B, 3, H, W)`` floats in [0, 1]; each crop comes back ImageNet-normalised.
    """
    crops = [_crop(images, global_size, global_scale, gen, hue) for _ in range(2)]
    return crops + [_crop(images, local_size, local_scale, gen, hue) for _ in range(local_crops)]


def learning_rate(step: int, total_steps: int, lr: float, warmup: float) -> float:
    """DINO's learning rate at ``step`` (0-based) of ``total_steps``: a linear warm-up over
    the first ``warmup`` share of the steps, then a cosine decay to 1 % of ``lr``."""
    warm = max(1, round(warmup * total_steps))
    if step < warm:
        return lr * (step + 1) / warm
    return lr * (0.01 + 0.99 * _cosine(step, total_steps))


def teacher_momentum(step: int, total_steps: int, momentum: float) -> float:
    """The teacher's EMA momentum at ``step``: rises on a cosine from ``momentum`` to 1, so
    the teacher settles as the student does."""
    return 1 - (1 - momentum) * _cosine(step, total_steps)


def _cosine(step: int, total_steps: int) -> float:
    progress = min(step / max(total_steps - 1, 1), 1.0)
    return 0.5 * (1 + math.cos(math.pi * progress))
