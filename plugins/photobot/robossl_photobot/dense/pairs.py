"""Pixel correspondences between two views of one scene, from depth and camera poses.

What the robot knows of its own views is enough: a pixel of view A with depth is a 3-D
point (the camera's pose comes from the arm's kinematics), which projects into view B; it is
a match where B sees that surface (B's depth agrees there, so it is not occluded). No label
enters. Non-matches are pixels of B drawn away from a match's true place, as Dense Object
Nets draws them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robossl_photobot.matchers import transfer_points

__all__ = ["PixelPairs", "sample_pixel_pairs", "with_non_matches"]


@dataclass(frozen=True)
class PixelPairs:
    """Integer pixel indices ``(n,)`` (row-major, ``v * W + u``) of matches and non-matches.

    ``match_a[i]`` and ``match_b[i]`` see the same surface point; ``non_a[j]`` and
    ``non_b[j]`` do not (``non_b`` lies at least ``min_offset_px`` from ``non_a``'s match).
    """

    match_a: np.ndarray
    match_b: np.ndarray
    non_a: np.ndarray
    non_b: np.ndarray


def sample_pixel_pairs(
    depth_a: np.ndarray,
    T_a: np.ndarray,
    depth_b: np.ndarray,
    T_b: np.ndarray,
    K: np.ndarray,
    gen: np.random.Generator,
    matches: int = 1024,
    non_matches_per_match: int = 16,
    min_offset_px: float = 4.0,
) -> PixelPairs:
    """Up to ``matches`` matches drawn uniformly over A's pixels with depth (fewer when the
    views overlap little), and ``non_matches_per_match`` non-matches for each."""
    height, width = depth_a.shape
    candidates = np.flatnonzero(depth_a.ravel() > 0)
    if len(candidates) == 0:
        return PixelPairs(*(np.zeros(0, np.int64) for _ in range(4)))
    drawn = gen.choice(candidates, size=min(len(candidates), 2 * matches), replace=False)
    points_a = np.stack([drawn % width, drawn // width], 1).astype(np.float64)
    where_b = transfer_points(points_a, depth_a, T_a, depth_b, T_b, K)
    known = np.isfinite(where_b).all(1)
    uv_b = np.rint(where_b[known]).astype(np.int64)
    inside = (uv_b[:, 0] >= 0) & (uv_b[:, 0] < width) & (uv_b[:, 1] >= 0) & (uv_b[:, 1] < height)
    match_a = drawn[known][inside][:matches]
    uv_b = uv_b[inside][:matches]
    match_b = uv_b[:, 1] * width + uv_b[:, 0]
    return with_non_matches(
        match_a, match_b, (height, width), gen, non_matches_per_match, min_offset_px
    )


def with_non_matches(
    match_a: np.ndarray,
    match_b: np.ndarray,
    shape: tuple[int, int],
    gen: np.random.Generator,
    non_matches_per_match: int = 16,
    min_offset_px: float = 4.0,
) -> PixelPairs:
    """The matches with ``non_matches_per_match`` non-matches for each: pixels of B drawn
    uniformly, kept where at least ``min_offset_px`` from the match's true place."""
    height, width = shape
    uv_b = np.stack([match_b % width, match_b // width], 1)
    repeat = np.repeat(np.arange(len(match_a)), non_matches_per_match)
    random_b = np.stack(
        [gen.integers(0, width, len(repeat)), gen.integers(0, height, len(repeat))], 1
    )
    far = np.linalg.norm(random_b - uv_b[repeat], axis=1) >= min_offset_px
    non_b = random_b[far, 1] * width + random_b[far, 0]
    return PixelPairs(match_a, match_b, match_a[repeat[far]], non_b)
