"""ResNet18 (He et al., 2016) on stacked wrist frames: the policy's backbone (section 5.3.3).

The architecture is torchvision's ``resnet18`` layer for layer (7x7 stride-2 stem, 3x3 max
pool, BasicBlocks ``[2, 2, 2, 2]`` at widths 64-128-256-512, global average pooling) with
randomly initialised weights, as ``weights=None`` gives. Written here instead of imported
because the first convolution takes 12 channels (the current and three previous RGB frames)
and tests need a narrow variant: ``width`` scales every stage (64 is the real network; 8
trains in seconds at 64x64). Initialisation follows torchvision: Kaiming-normal convolutions
(fan-out), BatchNorm weights 1 and biases 0.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

__all__ = ["BasicBlock", "ResNet18"]

STAGES = (2, 2, 2, 2)


class BasicBlock(nn.Module):
    """Two 3x3 convolutions with a residual connection (projected when the shape changes)."""

    def __init__(self, in_channels: int, channels: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, channels, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(channels)
        self.conv2 = nn.Conv2d(channels, channels, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(channels)
        self.downsample = None
        if stride != 1 or in_channels != channels:
            self.downsample = nn.Sequential(
                nn.Conv2d(in_channels, channels, 1, stride, bias=False), nn.BatchNorm2d(channels)
            )

    def forward(self, x: Tensor) -> Tensor:
        """``relu(bn(conv(relu(bn(conv(x))))) + shortcut(x))``."""
        shortcut = x if self.downsample is None else self.downsample(x)
        out = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(out)) + shortcut)


class ResNet18(nn.Module):
    """ResNet18 mapping ``(B, in_channels, H, W)`` images to ``(B, 8 * width)`` features.

    Args:
        in_channels: input channels (12: four stacked RGB frames).
        width: channels of the first stage; the stages have ``width * (1, 2, 4, 8)``.
        num_classes: add torchvision's final linear layer with this many outputs (None: the
            pooled features are the output, which is what the policy's MLP reads).
    """

    def __init__(self, in_channels: int = 12, width: int = 64, num_classes: int | None = None):
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, width, 7, 2, 3, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(3, 2, 1),
        )
        layers, channels = [], width
        for i, blocks in enumerate(STAGES):
            out = width * 2**i
            stride = 1 if i == 0 else 2
            layers += [BasicBlock(channels, out, stride)]
            layers += [BasicBlock(out, out, 1) for _ in range(blocks - 1)]
            channels = out
        self.layers = nn.Sequential(*layers)
        self.num_features = channels
        self.fc = None if num_classes is None else nn.Linear(channels, num_classes)
        self._init_weights()

    def _init_weights(self) -> None:
        for module in self.modules():
            if isinstance(module, nn.Conv2d):
                nn.init.kaiming_normal_(module.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(module, nn.BatchNorm2d):
                nn.init.ones_(module.weight)
                nn.init.zeros_(module.bias)

    def forward(self, x: Tensor) -> Tensor:
        """Pooled features ``(B, 8 * width)``, or class logits when ``num_classes`` is set."""
        features = self.layers(self.stem(x)).mean(dim=(2, 3))
        return features if self.fc is None else self.fc(features)
