"""A small fully convolutional network mapping an RGB image to a D-dim descriptor per pixel.

Dense Object Nets used a ResNet-34 FCN; a CPU budget of an hour buys far less, so this is a
four-level encoder (strides 1, 2, 4, 8; two dilated convolutions at 1/8 take the receptive
field to 125 px, more than a 96 px render's height, which a cross-scene match needs: a mug's
rim is a rim by its surroundings) and a decoder that upsamples with skip connections back
to half resolution. The descriptors are bilinearly upsampled to the input size. GroupNorm,
not BatchNorm: a batch is a few image pairs.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

__all__ = ["DescriptorNet", "normalise_images"]

_MEAN = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
_STD = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)


def normalise_images(images: Tensor) -> Tensor:
    """``(B, 3, H, W)`` in [0, 1] -> the network's input (ImageNet mean and std)."""
    return (images - _MEAN.to(images)) / _STD.to(images)


def _conv(inputs: int, outputs: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(inputs, outputs, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.GroupNorm(min(8, outputs // 4), outputs),
        nn.ReLU(inplace=True),
    )


class DescriptorNet(nn.Module):
    """``forward(images (B, 3, H, W) in [0, 1]) -> descriptors (B, dim, H, W)``.

    Args:
        dim: descriptor dimension (Dense Object Nets: 3 to 16).
        width: channels of the first level; the others are 1.5x, 2x and 3x it.
        saliency: one more output channel, the logit that a pixel is on a subject (an
            object or the person), which :meth:`describe` returns beside the descriptors.
    """

    def __init__(self, dim: int = 16, width: int = 32, saliency: bool = False):
        super().__init__()
        w1, w2, w3, w4 = width, width * 3 // 2, width * 2, width * 3
        self.dim, self.saliency = dim, saliency
        self.level1 = _conv(3, w1)
        self.level2 = nn.Sequential(_conv(w1, w2, stride=2), _conv(w2, w2))
        self.level3 = nn.Sequential(_conv(w2, w3, stride=2), _conv(w3, w3))
        self.level4 = nn.Sequential(
            _conv(w3, w4, stride=2), _conv(w4, w4, dilation=2), _conv(w4, w4, dilation=4)
        )
        self.up3 = _conv(w4 + w3, w3)
        self.up2 = _conv(w3 + w2, w2)
        self.head = nn.Conv2d(w2, dim + int(saliency), 1)

    def forward(self, images: Tensor) -> Tensor:
        return self.describe(images)[0]

    def describe(self, images: Tensor) -> tuple[Tensor, Tensor | None]:
        """Descriptors ``(B, dim, H, W)`` and the saliency logits ``(B, H, W)`` (None
        without the saliency head)."""
        height, width = images.shape[-2:]
        x1 = self.level1(normalise_images(images))
        x2 = self.level2(x1)
        x3 = self.level3(x2)
        x4 = self.level4(x3)
        y3 = self.up3(torch.cat([_resize(x4, x3), x3], 1))
        y2 = self.up2(torch.cat([_resize(y3, x2), x2], 1))
        out = self.head(y2)
        out = F.interpolate(out, size=(height, width), mode="bilinear", align_corners=False)
        return out[:, : self.dim], (out[:, self.dim] if self.saliency else None)


def _resize(x: Tensor, like: Tensor) -> Tensor:
    return F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)
