"""Input degradations of the robustness experiments (sections 3.9.1-3.9.2, Figs. 3.4-3.10).

The dissertation corrupts initial frames with Gaussian pixel noise and with obstructions, and
the control experiments occlude frames for a number of times and durations. Here:

- ``noise``: additive Gaussian pixel noise of standard deviation ``level`` (intensities in
  [0, 1]), clipped back to [0, 1];
- ``occlusion``: ``boxes`` boxes per frame (one by default), each covering the fraction
  ``level / boxes`` of the image area at a random place (they may overlap), filled with
  ``fill``;
- ``dropped``: each frame is blanked (``fill`` everywhere; NaN allowed) with probability
  ``level``.

All randomness (noise, box placement, which frames drop) comes from the ``generator`` passed
in, so a comparison of two models sees identical corruptions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from robossl.errors import ConfigError

__all__ = ["KINDS", "corrupt", "frame_mask"]

KINDS = ("noise", "occlusion", "dropped")


def corrupt(
    images: Tensor,
    kind: str,
    level: float,
    generator: torch.Generator | None = None,
    *,
    frames: Tensor | Sequence[int] | None = None,
    fill: float = 0.0,
    boxes: int = 1,
    return_mask: bool = False,
) -> Tensor | tuple[Tensor, Tensor]:
    """Return a corrupted copy of a batch of image sequences.

    Args:
        images: ``(B, T, C, H, W)`` (or ``(T, C, H, W)``) intensities in [0, 1].
        kind: ``"noise"``, ``"occlusion"`` or ``"dropped"``.
        level: noise standard deviation, occluded area fraction in (0, 1], or drop probability.
        generator: torch generator for every random draw (seed it for reproducible placement).
        frames: which time steps may be corrupted: a sequence of time indices or a bool mask
            broadcastable to ``(B, T)``; None for all.
        fill: value of occluding boxes and dropped frames (0 = black, ``nan`` = missing).
        boxes: occluding boxes per frame (``occlusion`` only).
        return_mask: also return the ``(B, T)`` bool mask of the frames actually corrupted.

    Returns:
        The corrupted images (same shape and dtype), and the mask when ``return_mask``.

    Raises:
        ConfigError: unknown ``kind``, ``level`` out of range, or bad ``frames``.
    """
    if kind not in KINDS:
        raise ConfigError(f"corrupt: kind must be one of {KINDS}, got {kind!r}")
    _check_level(kind, level)
    single = images.dim() == 4
    x = images.unsqueeze(0) if single else images
    if x.dim() != 5:
        raise ConfigError(
            f"corrupt: images must be (B, T, C, H, W) or (T, C, H, W), got {tuple(images.shape)}"
        )
    if isinstance(boxes, bool) or not isinstance(boxes, int) or boxes < 1:
        raise ConfigError(f"corrupt: boxes must be a positive integer, got {boxes!r}")
    eligible = frame_mask(frames, x.shape[0], x.shape[1], x.device)
    if kind == "occlusion":
        out, mask = x.clone(), eligible & (level > 0)
        for _ in range(boxes):
            out = _occlusion(out, level / boxes, generator, eligible, fill)
    else:
        out, mask = _CORRUPTIONS[kind](x.clone(), level, generator, eligible, fill)
    out, mask = (out[0], mask[0]) if single else (out, mask)
    return (out, mask) if return_mask else out


def frame_mask(frames, batch: int, steps: int, device=None) -> Tensor:
    """``(B, T)`` bool mask from time indices, a broadcastable mask, or None (all frames)."""
    if frames is None:
        return torch.ones(batch, steps, dtype=torch.bool, device=device)
    if isinstance(frames, Tensor) and frames.dtype == torch.bool:
        try:
            return torch.broadcast_to(frames.to(device), (batch, steps)).clone()
        except RuntimeError:
            raise ConfigError(
                f"corrupt: frames mask of shape {tuple(frames.shape)} does not broadcast to "
                f"(B={batch}, T={steps})"
            ) from None
    index = torch.as_tensor(list(frames) if not isinstance(frames, Tensor) else frames).long()
    if index.numel() and (index.min() < -steps or index.max() >= steps):
        raise ConfigError(f"corrupt: frame indices {index.tolist()} outside 0..{steps - 1}")
    mask = torch.zeros(batch, steps, dtype=torch.bool, device=device)
    mask[:, index.to(device)] = True
    return mask


def _check_level(kind: str, level: float) -> None:
    ok = isinstance(level, int | float) and math.isfinite(level) and level >= 0
    ok = ok and (kind == "noise" or level <= 1)
    if not ok:
        what = "a standard deviation >= 0" if kind == "noise" else "a fraction in [0, 1]"
        raise ConfigError(f"corrupt: level for {kind!r} must be {what}, got {level!r}")


def _noise(x: Tensor, level: float, generator, eligible: Tensor, fill: float):
    noise = torch.randn(x.shape, generator=generator, dtype=x.dtype).to(x.device)
    noisy = (x + level * noise).clamp(0.0, 1.0)
    keep = eligible[..., None, None, None]
    return torch.where(keep, noisy, x), eligible


def _occlusion(x: Tensor, level: float, generator, eligible: Tensor, fill: float) -> Tensor:
    B, T, _, H, W = x.shape
    h = max(1, round(H * math.sqrt(level))) if level > 0 else 0
    w = max(1, round(W * math.sqrt(level))) if level > 0 else 0
    # Top-left corners uniformly over the positions where the box fits; drawn for every frame
    # so the placement of a frame does not depend on which other frames are eligible.
    top = torch.randint(0, H - h + 1, (B, T), generator=generator).to(x.device)
    left = torch.randint(0, W - w + 1, (B, T), generator=generator).to(x.device)
    rows = torch.arange(H, device=x.device)
    cols = torch.arange(W, device=x.device)
    in_rows = (rows >= top[..., None]) & (rows < (top + h)[..., None])  # (B, T, H)
    in_cols = (cols >= left[..., None]) & (cols < (left + w)[..., None])  # (B, T, W)
    box = in_rows[..., :, None] & in_cols[..., None, :] & eligible[..., None, None]
    return x.masked_fill(box[:, :, None], fill)


def _dropped(x: Tensor, level: float, generator, eligible: Tensor, fill: float):
    draw = torch.rand(eligible.shape, generator=generator).to(x.device)
    drop = eligible & (draw < level)
    return x.masked_fill(drop[..., None, None, None], fill), drop


_CORRUPTIONS = {"noise": _noise, "dropped": _dropped}
