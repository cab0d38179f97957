"""Where should the camera go? PnP from the current view's 3-D points to the reference's pixels.

Section 6.3.4: the current view's keypoints are back-projected with depth and the current
camera pose to world points; the reference's 2-D keypoints are their images in the wanted
view, so PnP with *our* intrinsics gives the camera pose that would reproduce the
reference's layout (the reference camera's own intrinsics are never needed, because the
reference is first scaled and padded to our image size: :func:`pad_reference`). Section
6.3.5: correspondences between different scenes have many outliers of varying size, hence
three estimators: plain EPnP (``"none"``), RANSAC with a fixed inlier threshold
(``("ransac", tau_px)``) and MAGSAC++ with only a maximum threshold
(``("magsac", max_threshold_px)``), both through OpenCV.

A problem without a solution (fewer than 4 correspondences with depth, points on a line,
a solver that fails or puts the points behind the camera) is a :class:`ViewSolution` with
``ok = False``, the current pose (stay put, as the robot did in the paper) and a message;
never an exception.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from robossl.errors import ConfigError
from robossl_photobot.camera import back_project, sample_depth

__all__ = [
    "PaddedReference",
    "ViewSolution",
    "crop_photo",
    "estimator_name",
    "pad_reference",
    "parse_estimator",
    "solve_view",
]

Estimator = str | Sequence


@dataclass(frozen=True)
class ViewSolution:
    """The camera pose that would match the reference, and how it was found.

    ``inliers`` ``(n,)`` marks the correspondences the estimator kept (False for those
    without depth); ``reprojection_error_px`` is their mean reprojection error in the
    reference (NaN when not ``ok``). When ``ok`` is False, ``T_world_camera_target`` is
    the current pose and ``message`` says why.
    """

    T_world_camera_target: np.ndarray
    inliers: np.ndarray
    reprojection_error_px: float
    message: str
    ok: bool = True


def parse_estimator(estimator: Estimator) -> tuple[str, float | None]:
    """``"none"``, ``("ransac", tau_px)`` or ``("magsac", max_threshold_px)`` checked.

    Lists (as a YAML config gives them) are accepted for the tuples.

    Raises:
        ConfigError: any other value, or a threshold that is not a positive number.
    """
    if isinstance(estimator, str):
        if estimator == "none":
            return "none", None
    elif len(estimator) == 2 and estimator[0] in ("ransac", "magsac"):
        threshold = estimator[1]
        number = isinstance(threshold, int | float) and not isinstance(threshold, bool)
        if number and np.isfinite(threshold) and threshold > 0:
            return str(estimator[0]), float(threshold)
    raise ConfigError(
        f"estimator {estimator!r} is not one of 'none', ('ransac', tau_px), "
        "('magsac', max_threshold_px) with a positive threshold in pixels"
    )


def estimator_name(estimator: Estimator) -> str:
    """A short label for tables and plots: ``none``, ``ransac_10``, ``magsac_50``."""
    kind, threshold = parse_estimator(estimator)
    return kind if threshold is None else f"{kind}_{threshold:g}"


def _failure(T_cur: np.ndarray, n: int, message: str) -> ViewSolution:
    return ViewSolution(
        np.array(T_cur, dtype=np.float64), np.zeros(n, bool), np.nan, message, False
    )


def _spread(points: np.ndarray) -> float:
    """Second singular value over the first of the centred points: 0 on a line or a point."""
    values = np.linalg.svd(points - points.mean(0), compute_uv=False)
    return float(values[1] / values[0]) if values[0] > 1e-12 else 0.0


def solve_view(
    points_ref: np.ndarray,
    points_cur: np.ndarray,
    depth_cur: np.ndarray,
    K: np.ndarray,
    T_world_camera_cur: np.ndarray,
    estimator: Estimator,
    *,
    random_state: int = 0,
    max_iterations: int = 2000,
    confidence: float = 0.999,
) -> ViewSolution:
    """The camera pose whose image of the current view's keypoints is ``points_ref``.

    Args:
        points_ref: ``(n, 2)`` pixels in the (padded) reference, our image size.
        points_cur: ``(n, 2)`` the matching pixels of the current view.
        depth_cur: ``(H, W)`` depth of the current view, metres, 0 where unknown.
        K: ``(3, 3)`` intrinsics of our camera.
        T_world_camera_cur: ``(4, 4)`` the current camera pose.
        estimator: ``"none"``, ``("ransac", tau_px)`` or ``("magsac", max_threshold_px)``.
        random_state: seed of the robust estimators' sampling.

    RANSAC's estimate is polished by Levenberg-Marquardt on its inliers. MAGSAC++'s pose
    is used as OpenCV returns it, and its inliers are those within its maximum threshold
    (``UsacParams.threshold``), both measured by ``plugins/photobot/benchmarks/
    magsac_settings.py``: the returned mask keeps residuals up to the threshold and no
    further; ``final_polisher`` (any of its four values) leaves the pose unchanged; and
    Levenberg-Marquardt on that mask moves the pose away from the one returned, further
    from the truth (19.7 against 18.9 mm at a 10 px maximum, 207 against 103 mm at 50 px),
    so the pose is not the least-squares fit of its mask and is not refined here.
    """
    kind, threshold = parse_estimator(estimator)
    points_ref = np.asarray(points_ref, dtype=np.float64).reshape(-1, 2)
    points_cur = np.asarray(points_cur, dtype=np.float64).reshape(-1, 2)
    n = len(points_cur)
    if len(points_ref) != n:
        return _failure(T_world_camera_cur, n, f"{len(points_ref)} reference points for {n}")
    z = sample_depth(depth_cur, points_cur)
    usable = np.flatnonzero((z > 0) & np.isfinite(points_ref).all(1) & np.isfinite(z))
    if len(usable) < 4:
        return _failure(
            T_world_camera_cur,
            n,
            f"only {len(usable)} of {n} correspondences have depth; PnP needs 4, camera not moved",
        )
    world = back_project(points_cur[usable], z[usable], K, T_world_camera_cur)
    image = points_ref[usable]
    if _spread(world) < 1e-6 or _spread(image) < 1e-6:
        return _failure(T_world_camera_cur, n, "degenerate PnP: the points lie on a line")
    try:
        found, rvec, tvec, kept = _estimate(
            kind, threshold, world, image, K, random_state, max_iterations, confidence
        )
    except cv2.error as exc:
        return _failure(T_world_camera_cur, n, f"PnP failed in OpenCV: {exc.err}")
    if not found or kept is None or len(kept) < 4:
        return _failure(T_world_camera_cur, n, f"{kind} PnP found no solution, camera not moved")
    kept = np.asarray(kept).ravel()
    if kind == "ransac":  # MAGSAC++'s own pose beats LM on its mask (see the docstring)
        rvec, tvec = cv2.solvePnPRefineLM(world[kept], image[kept], K, None, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    T_camera_world = np.eye(4)
    T_camera_world[:3, :3], T_camera_world[:3, 3] = R, tvec.ravel()
    if not np.isfinite(T_camera_world).all():
        return _failure(T_world_camera_cur, n, "degenerate PnP: a non-finite pose")
    in_camera = world[kept] @ R.T + tvec.ravel()
    if (in_camera[:, 2] <= 0).mean() > 0.5:
        return _failure(
            T_world_camera_cur, n, "degenerate PnP: the solution sees the points from behind"
        )
    projected, _ = cv2.projectPoints(world[kept], rvec, tvec, K, None)
    error = float(np.linalg.norm(projected.reshape(-1, 2) - image[kept], axis=1).mean())
    inliers = np.zeros(n, bool)
    inliers[usable[kept]] = True
    return ViewSolution(
        np.linalg.inv(T_camera_world),
        inliers,
        error,
        f"{kind}: {len(kept)} inliers of {n} correspondences, "
        f"mean reprojection error {error:.2f} px",
    )


def _estimate(kind, threshold, world, image, K, seed, max_iterations, confidence):
    """OpenCV's solver of one kind -> (found, rvec, tvec, inlier indices)."""
    if kind == "none":
        found, rvec, tvec = cv2.solvePnP(world, image, K, None, flags=cv2.SOLVEPNP_EPNP)
        return found, rvec, tvec, np.arange(len(world))
    if kind == "ransac":
        cv2.setRNGSeed(seed)
        found, rvec, tvec, kept = cv2.solvePnPRansac(
            world,
            image,
            K,
            None,
            iterationsCount=max_iterations,
            reprojectionError=threshold,
            confidence=confidence,
            flags=cv2.SOLVEPNP_EPNP,
        )
        return found, rvec, tvec, kept
    params = cv2.UsacParams()
    params.score = cv2.SCORE_METHOD_MAGSAC
    params.loMethod = cv2.LOCAL_OPTIM_SIGMA
    params.threshold = threshold
    params.confidence = confidence
    params.maxIterations = max_iterations
    params.sampler = cv2.SAMPLING_UNIFORM
    params.randomGeneratorState = seed
    found, _, rvec, tvec, kept = cv2.solvePnPRansac(world, image, K, None, params=params)
    return found, rvec, tvec, kept


@dataclass(frozen=True)
class PaddedReference:
    """The reference scaled to fit our image and padded to its size (section 6.3.4).

    ``box`` ``(x0, y0, x1, y1)`` is where the reference lies in ``image``; ``scale`` is
    padded pixels per reference pixel.
    """

    image: np.ndarray
    box: tuple[int, int, int, int]
    scale: float

    def to_padded(self, points: np.ndarray) -> np.ndarray:
        """Reference pixels ``(n, 2)`` -> pixels of the padded image."""
        offset = np.array(self.box[:2], dtype=np.float64)
        return (np.asarray(points, dtype=np.float64) + 0.5) * self.scale - 0.5 + offset


def pad_reference(reference: np.ndarray, height: int, width: int) -> PaddedReference:
    """Scale ``reference`` as large as fits ``height x width`` unchanged in aspect, pad black.

    Centred, so PnP puts the reference's content in the middle of our view, filling it as
    far as the aspect ratios allow; :func:`crop_photo` cuts the final photo back to the box.
    """
    if reference.ndim == 2:  # grayscale
        reference = np.repeat(reference[..., None], 3, axis=2)
    h, w = reference.shape[:2]
    if h == 0 or w == 0:
        raise ConfigError(f"the reference image is empty ({h} x {w} px)")
    scale = min(width / w, height / h)
    new_w, new_h = min(width, max(1, round(w * scale))), min(height, max(1, round(h * scale)))
    resized = cv2.resize(
        reference, (new_w, new_h), interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC
    )
    x0, y0 = (width - new_w) // 2, (height - new_h) // 2
    image = np.zeros((height, width, 3), dtype=np.uint8)
    image[y0 : y0 + new_h, x0 : x0 + new_w] = resized[..., :3]
    return PaddedReference(image, (x0, y0, x0 + new_w, y0 + new_h), new_w / w)


def crop_photo(photo: np.ndarray, padded: PaddedReference) -> np.ndarray:
    """The final photo cut to the reference's aspect ratio (the padded box)."""
    x0, y0, x1, y1 = padded.box
    return photo[y0:y1, x0:x1]
