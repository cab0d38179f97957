"""Correspondences between a reference photo and the camera's view (section 6.3.3).

Three matchers behind one protocol, so PnP and outlier rejection can be studied apart from
feature quality:

- :class:`DinoMatcher`, the method of Amir et al.: keys of an intermediate ViT layer as
  dense descriptors with log-binned context, best-buddy pairs, K-means on the pairs'
  concatenated descriptors and the most salient pair per cluster, so the ``k`` matches are
  both confident and spread over the scene;
- :class:`SiftMatcher`, local appearance (SIFT + Lowe's ratio test), the baseline the
  dissertation says fails across scenes;
- :class:`OracleMatcher`, an oracle: true matches from ground truth with chosen
  localisation noise and a chosen share of (structured) outliers.

:func:`correct_share` scores matches against the true locations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from robossl.errors import ConfigError
from robossl_photobot.camera import back_project, project, sample_depth
from robossl_photobot.vit import VisionTransformer, build_vit, load_checkpoint, load_dino_weights

__all__ = [
    "DinoMatcher",
    "Matcher",
    "Matches",
    "OracleMatcher",
    "SiftMatcher",
    "correct_share",
    "log_bin",
    "transfer_points",
]

_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)


@dataclass(frozen=True)
class Matches:
    """``points_a[i]`` in image A matches ``points_b[i]`` in image B (pixels, ``(n, 2)``).

    ``n <= k``: a matcher returns fewer when it finds fewer. ``scores`` ``(n,)`` is the
    matcher's confidence (larger is better), comparable only within one matcher.
    """

    points_a: np.ndarray
    points_b: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.points_a)

    @staticmethod
    def empty() -> Matches:
        """No matches (an image without texture or salient content)."""
        return Matches(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))


@runtime_checkable
class Matcher(Protocol):
    """What view adjustment needs from a feature backend."""

    def match(self, image_a: np.ndarray, image_b: np.ndarray, k: int) -> Matches:
        """Up to ``k`` correspondences between two RGB ``(H, W, 3)`` uint8 images."""
        ...


def correct_share(
    matches: Matches,
    true_points_b: np.ndarray,
    tolerance_px: float = 10.0,
) -> tuple[float, int]:
    """Share of matches within ``tolerance_px`` of the true match, and how many were scored.

    ``true_points_b`` ``(n, 2)`` is where each ``points_a`` truly is in image B, NaN where
    that is unknown (no depth, occluded); those matches are left out of the share.
    """
    known = np.isfinite(true_points_b).all(axis=1)
    if not known.any():
        return float("nan"), 0
    error = np.linalg.norm(matches.points_b[known] - true_points_b[known], axis=1)
    return float((error <= tolerance_px).mean()), int(known.sum())


def transfer_points(
    points_a: np.ndarray,
    depth_a: np.ndarray,
    T_a: np.ndarray,
    depth_b: np.ndarray,
    T_b: np.ndarray,
    K: np.ndarray,
    tolerance_m: float = 0.02,
) -> np.ndarray:
    """Where pixels of view A truly are in view B of the same scene; NaN where unknown.

    Ground truth for matches of one scene seen twice: a point is unknown when A has no
    depth there, when it falls outside B or behind it, or when B's depth there is nearer by
    more than ``tolerance_m`` (occluded in B).
    """
    world = back_project(points_a, sample_depth(depth_a, points_a), K, T_a)
    pixels, z_b = project(world, K, T_b)
    seen = sample_depth(depth_b, np.nan_to_num(pixels, nan=-1.0))
    known = np.isfinite(pixels).all(1) & (z_b > 0) & (seen > 0) & (seen > z_b - tolerance_m)
    return np.where(known[:, None], pixels, np.nan)


def log_bin(keys: torch.Tensor, grid: tuple[int, int], scales: int = 2) -> torch.Tensor:
    """Each patch's descriptor with its neighbourhood's, ``(T, D * (1 + 8 * scales))``.

    Scale ``s`` averages the descriptors over ``3^s x 3^s`` windows and takes the 3 x 3
    windows around the patch at offsets of ``3^s`` patches (the centre once, at the finest
    scale): 17 bins for two scales, wider context at coarser resolution. Windows past the
    border take the nearest one inside (replicate padding).
    """
    rows, cols = grid
    x = keys.T.reshape(1, -1, rows, cols)
    bins = []
    for level in range(scales):
        width = 3**level
        pooled = x
        if width > 1:
            pooled = F.avg_pool2d(x, width, stride=1, padding=width // 2, count_include_pad=False)
        padded = F.pad(pooled, (width, width, width, width), mode="replicate")
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if level and di == dj == 0:
                    continue
                r0, c0 = width + di * width, width + dj * width
                bins.append(padded[:, :, r0 : r0 + rows, c0 : c0 + cols])
    return torch.cat(bins, dim=1).flatten(2)[0].T


@dataclass(frozen=True)
class _Dense:
    """Descriptors of one image: unit rows ``(T, D)``, saliency ``(T,)`` in [0, 1] and how
    patch indices map to pixels of the original image."""

    descriptors: torch.Tensor
    saliency: torch.Tensor
    grid: tuple[int, int]
    scale: tuple[float, float]  # original / resized, (x, y)


class DinoMatcher:
    """Semantic correspondences from a DINO ViT (Amir et al., as PhotoBot uses them).

    Args:
        model: the ViT (random, :func:`~robossl_photobot.vit.load_dino_weights`, or trained by
            :mod:`~robossl_photobot.dino_model`); its stride is set to ``stride``.
        layer: the block whose keys are the descriptors (0-based); default ``depth - 3``,
            layer 9 of ViT-S/8 as in Amir et al.
        stride: patch-embedding stride (4 for 8 px patches: a 55 x 55 grid at 224 px).
        load_size: the images' short side is resized to this before the ViT.
        scales: log-binning scales (2: 3 x 3 neighbourhoods at two scales, 17 bins).
        fg_threshold: patches whose normalised CLS attention is below this in either image
            are background and form no pair.
        n_init: K-means restarts.
        random_state: seeds K-means, so a matcher gives the same matches for the same input.
    """

    def __init__(
        self,
        model: VisionTransformer,
        *,
        layer: int | None = None,
        stride: int = 4,
        load_size: int = 224,
        scales: int = 2,
        fg_threshold: float = 0.05,
        n_init: int = 4,
        random_state: int = 0,
    ):
        self.model = model.eval()
        self.model.set_stride(stride)
        depth = model.config.depth
        self.layer = depth - 3 if layer is None else layer
        if not 0 <= self.layer < depth:
            raise ConfigError(f"layer {self.layer} is outside 0..{depth - 1} of this ViT")
        self.load_size = load_size
        self.scales = scales
        self.fg_threshold = fg_threshold
        self.n_init = n_init
        self.random_state = random_state

    @classmethod
    def from_dino_weights(cls, path: str | Path, **kwargs) -> DinoMatcher:
        """ViT-S/8 with the official DINO weights from a local file (``dino_weights``)."""
        return cls(load_dino_weights(build_vit("vit_s8"), path), **kwargs)

    @classmethod
    def from_checkpoint(cls, path: str | Path, **kwargs) -> DinoMatcher:
        """The ViT of a checkpoint of ours (:func:`~robossl_photobot.vit.load_checkpoint`)."""
        return cls(load_checkpoint(path), **kwargs)

    def dense(self, image: np.ndarray) -> _Dense:
        """Log-binned unit descriptors and saliency of every patch of one image."""
        height, width = image.shape[:2]
        factor = self.load_size / min(height, width)
        size = (max(1, round(width * factor)), max(1, round(height * factor)))
        resized = cv2.resize(
            image, size, interpolation=cv2.INTER_AREA if factor < 1 else cv2.INTER_CUBIC
        )
        normalised = (resized.astype(np.float32) / 255.0 - _MEAN) / _STD
        batch = torch.from_numpy(normalised).permute(2, 0, 1)[None].contiguous()
        with torch.inference_mode():
            out = self.model.features(batch, self.layer)
            descriptors = F.normalize(log_bin(out.keys[0], out.grid, self.scales), dim=1)
            saliency = out.cls_attention[0].mean(0)
            span = saliency.max() - saliency.min()
            saliency = (saliency - saliency.min()) / span.clamp_min(1e-12)
        return _Dense(descriptors, saliency, out.grid, (width / size[0], height / size[1]))

    def pixels(self, dense: _Dense, index: np.ndarray) -> np.ndarray:
        """Pixel ``(u, v)`` in the original image of patch indices: the patch centre
        ``idx * stride + patch / 2`` of the resized image, scaled back (pixel centres at
        integers, hence the half-pixel shifts)."""
        rows, cols = np.divmod(np.asarray(index), dense.grid[1])
        half = self.model.config.patch_size / 2
        x = cols * self.model.stride + half
        y = rows * self.model.stride + half
        return np.stack([x * dense.scale[0] - 0.5, y * dense.scale[1] - 0.5], axis=1)

    def match(self, image_a: np.ndarray, image_b: np.ndarray, k: int) -> Matches:
        """Up to ``k`` salient best-buddy pairs, one per K-means cluster."""
        from sklearn.cluster import KMeans

        a, b = self.dense(image_a), self.dense(image_b)
        with torch.inference_mode():
            similarity = a.descriptors @ b.descriptors.T
            nearest_ab = similarity.argmax(1)
            nearest_ba = similarity.argmax(0)
            idx_a = torch.arange(len(nearest_ab))
            buddies = nearest_ba[nearest_ab] == idx_a
            foreground = (a.saliency > self.fg_threshold) & (
                b.saliency[nearest_ab] > self.fg_threshold
            )
            pairs_a = idx_a[buddies & foreground]
            pairs_b = nearest_ab[pairs_a]
        if len(pairs_a) == 0:
            return Matches.empty()
        clusters = min(k, len(pairs_a))
        joint = torch.cat([a.descriptors[pairs_a], b.descriptors[pairs_b]], dim=1).numpy()
        labels = KMeans(clusters, n_init=self.n_init, random_state=self.random_state).fit_predict(
            joint.astype(np.float64)
        )
        salience = (a.saliency[pairs_a] + b.saliency[pairs_b]).numpy()
        chosen = [
            np.flatnonzero(labels == c)[salience[labels == c].argmax()] for c in range(clusters)
        ]
        chosen = np.array(sorted(chosen, key=lambda i: -salience[i]))
        scores = similarity[pairs_a[chosen], pairs_b[chosen]].numpy().astype(np.float64)
        return Matches(
            self.pixels(a, pairs_a[chosen].numpy()), self.pixels(b, pairs_b[chosen].numpy()), scores
        )


class SiftMatcher:
    """SIFT keypoints matched by nearest descriptor, kept by Lowe's ratio test.

    The ``k`` matches with the lowest ratio of nearest to second-nearest distance are
    returned; ``scores`` is ``1 - ratio``.
    """

    def __init__(self, ratio: float = 0.75, max_features: int = 0):
        if not 0 < ratio <= 1:
            raise ConfigError(f"SIFT ratio {ratio} must be in (0, 1]")
        self.ratio = ratio
        self.sift = cv2.SIFT_create(nfeatures=max_features)

    def match(self, image_a: np.ndarray, image_b: np.ndarray, k: int) -> Matches:
        """Up to ``k`` ratio-test matches (fewer on images with little texture)."""
        found = [
            self.sift.detectAndCompute(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY), None)
            for im in (image_a, image_b)
        ]
        (keys_a, desc_a), (keys_b, desc_b) = found
        if desc_a is None or desc_b is None or len(desc_b) < 2:
            return Matches.empty()
        pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(desc_a, desc_b, k=2)
        kept = [
            (first.distance / max(second.distance, 1e-12), first)
            for first, second in (p for p in pairs if len(p) == 2)
            if first.distance < self.ratio * second.distance
        ]
        kept.sort(key=lambda item: item[0])
        kept = kept[:k]
        if not kept:
            return Matches.empty()
        points_a = np.array([keys_a[m.queryIdx].pt for _, m in kept], dtype=np.float64)
        points_b = np.array([keys_b[m.trainIdx].pt for _, m in kept], dtype=np.float64)
        return Matches(points_a, points_b, 1.0 - np.array([r for r, _ in kept]))


class OracleMatcher:
    """An oracle, not a feature: true matches from ground truth, made noisy and partly wrong.

    It stands in for a semantic matcher whose error we choose, so PnP and outlier rejection
    can be studied apart from feature quality; it never makes a headline number.

    Args:
        truth: gives every known true match of two images as ``(points_a, points_b)``
            (the evaluators' semantic truth: objects and people only); ``k`` are drawn.
        outlier_rate: share of the drawn matches made wrong.
        noise_px: standard deviation of the Gaussian localisation noise added to every
            ``points_b`` (pixels), as a matcher's patch grid and blur would.
        decoys: ``points_a (n, 2) -> (n, 2)``, where a matcher would wrongly put each point
            (another instance of its class, the other hand; NaN where there is none): the
            structured outliers. Without it, or where it gives NaN, an outlier goes to a
            uniformly random pixel at least ``min_outlier_px`` from the true one.
        random_state: seed of the draws (a new generator per matcher; calls continue it).
    """

    def __init__(
        self,
        truth: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
        outlier_rate: float = 0.0,
        random_state: int | None = 0,
        min_outlier_px: float = 20.0,
        noise_px: float = 0.0,
        decoys: Callable[[np.ndarray], np.ndarray] | None = None,
    ):
        if not 0 <= outlier_rate <= 1:
            raise ConfigError(f"outlier_rate {outlier_rate} must be in [0, 1]")
        if not noise_px >= 0:
            raise ConfigError(f"noise_px {noise_px} must be >= 0 (a standard deviation in px)")
        self.truth = truth
        self.outlier_rate = outlier_rate
        self.min_outlier_px = min_outlier_px
        self.noise_px = noise_px
        self.decoys = decoys
        self.rng = np.random.default_rng(random_state)

    def match(self, image_a: np.ndarray, image_b: np.ndarray, k: int) -> Matches:
        """``k`` true matches (fewer if fewer are known), ``round(rate * k)`` made wrong,
        every one moved by the localisation noise."""
        points_a, points_b = (np.asarray(p, dtype=np.float64) for p in self.truth(image_a, image_b))
        if len(points_a) == 0:
            return Matches.empty()
        chosen = self.rng.choice(len(points_a), size=min(k, len(points_a)), replace=False)
        points_a, points_b = points_a[chosen], points_b[chosen].copy()
        wrong = self.rng.choice(
            len(chosen), size=round(self.outlier_rate * len(chosen)), replace=False
        )
        placed = np.full((len(wrong), 2), np.nan)
        if self.decoys is not None and len(wrong):
            placed = np.asarray(self.decoys(points_a[wrong]), dtype=np.float64).reshape(-1, 2)
        height, width = image_b.shape[:2]
        for j, i in enumerate(wrong):
            if np.isfinite(placed[j]).all():
                points_b[i] = placed[j]
                continue
            # the first of 64 uniform draws far enough away, else the farthest
            candidates = self.rng.uniform([0, 0], [width - 1, height - 1], size=(64, 2))
            distance = np.linalg.norm(candidates - points_b[i], axis=1)
            far = np.flatnonzero(distance >= self.min_outlier_px)
            points_b[i] = candidates[far[0] if len(far) else distance.argmax()]
        if self.noise_px > 0:
            points_b = points_b + self.rng.normal(0.0, self.noise_px, points_b.shape)
        return Matches(points_a, points_b, np.ones(len(chosen)))
