"""PnP view solutions: exact recovery, outlier rejection by estimator, bad input, padding."""

import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl_photobot.camera import back_project, project
from robossl_photobot.pnp import (
    crop_photo,
    estimator_name,
    pad_reference,
    parse_estimator,
    solve_view,
)

K = np.array([[110.0, 0.0, 63.5], [0.0, 110.0, 47.5], [0.0, 0.0, 1.0]])
H, W = 96, 128


def _pose(rotvec, position) -> np.ndarray:
    import cv2

    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rotvec, dtype=np.float64))[0]
    T[:3, 3] = position
    return T


def _problem(n=40, seed=0):
    """Integer pixels of the current view with depths, and their images in a target view."""
    rng = np.random.default_rng(seed)
    T_cur = _pose([0.1, -0.2, 0.05], [0.3, -0.1, -1.0])
    T_target = _pose([0.05, 0.1, -0.1], [0.1, 0.05, -1.2])
    cols, rows = rng.integers(5, W - 5, n), rng.integers(5, H - 5, n)
    pixels = np.stack([cols, rows], 1).astype(np.float64)
    depth = np.zeros((H, W), np.float32)
    depth[rows, cols] = rng.uniform(0.8, 1.6, n)
    world = back_project(pixels, depth[rows, cols].astype(np.float64), K, T_cur)
    reference, z = project(world, K, T_target)
    assert (z > 0).all()
    return pixels, reference, depth, T_cur, T_target


ESTIMATORS = [
    "none",
    ("ransac", 5),
    ("ransac", 10),
    ("ransac", 50),
    ("ransac", 200),
    ("magsac", 50),
]


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=estimator_name)
def test_exact_correspondences_recover_the_pose(estimator):
    pixels, reference, depth, T_cur, T_target = _problem()
    solution = solve_view(reference, pixels, depth, K, T_cur, estimator)
    assert solution.ok, solution.message
    assert np.abs(solution.T_world_camera_target - T_target).max() < 1e-6
    assert solution.inliers.all()
    assert solution.reprojection_error_px < 1e-4


def test_outliers_are_rejected_by_robust_estimators_only():
    pixels, reference, depth, T_cur, T_target = _problem(n=60, seed=1)
    rng = np.random.default_rng(2)
    wrong = rng.choice(60, 18, replace=False)  # 30 %
    reference = reference.copy()
    reference[wrong] = rng.uniform([0, 0], [W, H], (18, 2))
    plain = solve_view(reference, pixels, depth, K, T_cur, "none")
    assert np.abs(plain.T_world_camera_target[:3, 3] - T_target[:3, 3]).max() > 0.01
    for estimator in [("ransac", 10), ("magsac", 50)]:
        solution = solve_view(reference, pixels, depth, K, T_cur, estimator)
        assert solution.ok, solution.message
        assert np.abs(solution.T_world_camera_target - T_target).max() < 1e-6, estimator
        truly = np.ones(60, bool)
        truly[wrong] = False
        assert solution.inliers[truly].all()
        if estimator[0] == "ransac":  # MAGSAC++'s inliers are all within 50 px, wrong or not
            assert not solution.inliers[wrong].any()


def test_fewer_than_four_usable_or_collinear_points_are_a_message_not_an_exception():
    pixels, reference, depth, T_cur, _ = _problem(n=6)
    holes = depth.copy()
    for u, v in pixels[:3].astype(int):
        holes[v, u] = 0.0  # 3 of 6 have no depth
    for estimator in ESTIMATORS:
        solution = solve_view(reference, pixels, holes, K, T_cur, estimator)
        assert not solution.ok and "only 3 of 6" in solution.message
        assert np.array_equal(solution.T_world_camera_target, T_cur)
        assert not solution.inliers.any() and np.isnan(solution.reprojection_error_px)
    empty = solve_view(np.zeros((0, 2)), np.zeros((0, 2)), depth, K, T_cur, ("magsac", 50))
    assert not empty.ok and "needs 4" in empty.message
    line = np.stack([np.arange(10, 60, 5), np.full(10, 40)], 1).astype(np.float64)
    flat = np.zeros((H, W), np.float32)
    flat[40, 10:60:5] = 1.0
    collinear = solve_view(line + 3, line, flat, K, T_cur, "none")
    assert not collinear.ok and "degenerate" in collinear.message
    mismatched = solve_view(reference[:4], pixels, depth, K, T_cur, "none")
    assert not mismatched.ok


def test_estimators_are_checked():
    assert parse_estimator(["ransac", 10]) == ("ransac", 10.0)
    assert estimator_name(("magsac", 50)) == "magsac_50"
    for bad in ["ransac", ("ransac", 0), ("magsac", float("nan")), ("lmeds", 5), ("ransac", True)]:
        with pytest.raises(ConfigError, match="estimator"):
            parse_estimator(bad)


def test_padding_keeps_the_aspect_ratio_and_the_crop_inverts_it():
    portrait = np.full((200, 100, 3), 255, np.uint8)
    padded = pad_reference(portrait, H, W)
    assert padded.image.shape == (H, W, 3)
    x0, y0, x1, y1 = padded.box
    assert (y0, y1) == (0, H) and x1 - x0 == 48 and x0 == (W - 48) // 2
    assert padded.image[:, :x0].max() == 0 and padded.image[:, x0:x1].min() == 255
    assert crop_photo(padded.image, padded).shape == (H, 48, 3)
    # the centre of the reference maps to the centre of the box
    centre = padded.to_padded(np.array([[49.5, 99.5]]))[0]
    assert np.allclose(centre, [(x0 + x1) / 2 - 0.5, H / 2 - 0.5])
    gray = pad_reference(np.zeros((30, 40), np.uint8), H, W)
    assert gray.image.shape == (H, W, 3) and gray.box == (0, 0, W, H)


def _structured(seed: int, shift_px: float, share: float = 0.3):
    """A problem with 1 px noise whose wrong share is shifted by one common vector (a
    consistent wrong layout, as semantic confusions give), not scattered at random."""
    pixels, reference, depth, T_cur, T_target = _problem(n=60, seed=seed)
    rng = np.random.default_rng(seed + 1)
    noisy = reference + rng.normal(0, 1.0, reference.shape)
    wrong = rng.choice(len(noisy), round(share * len(noisy)), replace=False)
    noisy[wrong] += [shift_px, 0.0]
    return pixels, noisy, depth, T_cur, T_target


def test_structured_outliers_inside_magsacs_maximum_pull_the_pose_off():
    """Outliers shifted 25 px lie inside a 50 px maximum and outside a 10 px one: only the
    tight maximum rejects them (issue 21's probe), so a loose maximum is no free lunch."""
    errors = {10: [], 50: []}
    for seed in range(5):
        pixels, noisy, depth, T_cur, T_target = _structured(seed, 25.0)
        for maximum in errors:
            solution = solve_view(noisy, pixels, depth, K, T_cur, ("magsac", maximum))
            assert solution.ok, solution.message
            error = np.linalg.norm(solution.T_world_camera_target[:3, 3] - T_target[:3, 3])
            errors[maximum].append(error)
            if maximum == 10:  # the shifted points are rejected
                assert solution.inliers.sum() <= 0.75 * len(noisy)
    tight, loose = np.median(errors[10]), np.median(errors[50])
    assert tight < 0.05 and loose > 3 * tight, (tight, loose)


def test_magsacs_inlier_mask_stops_at_its_maximum_threshold():
    """The mask OpenCV returns keeps residuals up to ``max_threshold_px`` and none beyond,
    whatever MAGSAC++ weighs inside (checked with one probe point per solve)."""
    pixels, reference, depth, T_cur, _ = _problem(n=40, seed=3)
    for ratio, kept in ((0.9, True), (1.1, False), (2.0, False)):
        probe = reference.copy()
        probe[0] += [ratio * 10.0, 0.0]
        solution = solve_view(probe, pixels, depth, K, T_cur, ("magsac", 10.0))
        assert solution.ok and solution.inliers[0] == kept, (ratio, solution.message)
