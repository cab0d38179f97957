"""Reference photos in another medium: section 6.4.4's paintings, made from studio renders.

The dissertation used two famous paintings as references and judged the result by eye. A
render restyled keeps its ground truth (the geometry does not change, only the pixels), so
the same view-match scores can say how much a change of medium costs each matcher:

- ``stylization``: OpenCV's edge-preserving "watercolour" filter (:func:`cv2.stylization`);
- ``posterise``: colours cut to a few levels per channel (flat poster colours);
- ``hue``: every hue turned by 120 degrees (same shapes, other colours).
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

__all__ = ["STYLES", "Style", "stylise"]

Style = Literal["none", "stylization", "posterise", "hue"]
STYLES: tuple[str, ...] = ("none", "stylization", "posterise", "hue")


def stylise(rgb: np.ndarray, style: Style) -> np.ndarray:
    """``rgb`` ``(H, W, 3)`` uint8 in ``style`` (``none`` returns it unchanged)."""
    if style == "none":
        return rgb
    if style == "stylization":
        bgr = cv2.stylization(np.ascontiguousarray(rgb[..., ::-1]), sigma_s=30, sigma_r=0.45)
        return np.ascontiguousarray(bgr[..., ::-1])
    if style == "posterise":
        levels = 4
        step = 256 // levels
        return ((rgb // step) * step + step // 2).astype(np.uint8)
    if style == "hue":
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        hsv[..., 0] = ((hsv[..., 0].astype(int) + 60) % 180).astype(np.uint8)  # 180 = 360 deg
        return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    raise ValueError(f"unknown reference style {style!r}; known: {', '.join(STYLES)}")
