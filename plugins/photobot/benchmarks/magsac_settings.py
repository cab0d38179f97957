"""What OpenCV's MAGSAC++ does with the settings ``robossl_photobot.pnp`` gives it (issue 21).

Three probes on our camera's K (96 x 128 px, fovy 58), 60 scene points about a metre away:

1. **The inlier cut actually applied.** Exact inliers plus a few probe points whose
   reprojection residual is set exactly (r from 0.25 to 4 times the threshold); the pose is
   pinned by the inliers, so the mask OpenCV returns shows the largest residual it still
   calls an inlier, for RANSAC (tau) and MAGSAC++ (``UsacParams.threshold``).
2. **``final_polisher``.** The same noisy problem (1 px noise, 30 % uniform outliers at least
   20 px off) solved with each polisher and with none set; translation error in mm, median
   over seeds, and how far the polishers' poses differ.
3. **Is the pose polished?** Levenberg-Marquardt on MAGSAC++'s inliers afterwards: if it
   moves the pose, what OpenCV returns is not the least-squares pose of those inliers.
4. **Structured outliers inside the maximum.** 30 % of the points shifted by one common
   25 px vector (a consistent wrong layout, as semantic confusions make), MAGSAC++ at a
   10 px and a 50 px maximum and RANSAC at 10 and 50 px; median translation error in mm.

    OMP_NUM_THREADS=1 .venv/bin/python plugins/photobot/benchmarks/magsac_settings.py
"""

from __future__ import annotations

import cv2
import numpy as np

from robossl_photobot.camera import intrinsics

K = intrinsics(58.0, 96, 128)
POLISHERS = {
    "NONE_POLISHER": cv2.NONE_POLISHER,
    "LSQ_POLISHER": cv2.LSQ_POLISHER,
    "MAGSAC": cv2.MAGSAC,
    "COV_POLISHER": cv2.COV_POLISHER,
}


def scene(rng: np.random.Generator, n: int = 60):
    """World points in front of a camera at the origin and their exact pixels."""
    world = rng.uniform([-0.35, -0.25, 0.8], [0.35, 0.25, 1.3], (n, 3))
    rvec, tvec = np.zeros(3), np.zeros(3)
    pixels, _ = cv2.projectPoints(world, rvec, tvec, K, None)
    return world, pixels.reshape(-1, 2)


def magsac(world, pixels, threshold, seed, polisher=None):
    params = cv2.UsacParams()
    params.score = cv2.SCORE_METHOD_MAGSAC
    params.loMethod = cv2.LOCAL_OPTIM_SIGMA
    params.threshold = threshold
    params.confidence = 0.999
    params.maxIterations = 2000
    params.sampler = cv2.SAMPLING_UNIFORM
    params.randomGeneratorState = seed
    if polisher is not None:
        params.final_polisher = polisher
    found, _, rvec, tvec, kept = cv2.solvePnPRansac(world, pixels, K, None, params=params)
    return found, tvec, kept


def _magsac_full(world, pixels, threshold, seed):
    params = cv2.UsacParams()
    params.score = cv2.SCORE_METHOD_MAGSAC
    params.loMethod = cv2.LOCAL_OPTIM_SIGMA
    params.threshold = threshold
    params.confidence = 0.999
    params.maxIterations = 2000
    params.sampler = cv2.SAMPLING_UNIFORM
    params.randomGeneratorState = seed
    found, _, rvec, tvec, kept = cv2.solvePnPRansac(world, pixels, K, None, params=params)
    return found, rvec, tvec, kept


def ransac(world, pixels, threshold, seed):
    cv2.setRNGSeed(seed)
    found, rvec, tvec, kept = cv2.solvePnPRansac(
        world,
        pixels,
        K,
        None,
        iterationsCount=2000,
        reprojectionError=threshold,
        confidence=0.999,
        flags=cv2.SOLVEPNP_EPNP,
    )
    return found, tvec, kept


def inlier_cut(solver, threshold: float, seed: int = 0) -> float:
    """The largest probe residual (px) the solver keeps as an inlier: one probe point per
    solve, beside 60 exact inliers that pin the pose, its residual set to r x threshold."""
    rng = np.random.default_rng(seed)
    world, pixels = scene(rng, 60)
    kept_ratios = []
    for ratio in np.r_[np.linspace(0.5, 0.95, 10), np.linspace(0.96, 1.04, 9), [1.1, 1.5, 2, 3]]:
        probe_world, probe_pixel = scene(rng, 1)
        angle = rng.uniform(0, 2 * np.pi)
        probe_pixel = probe_pixel + ratio * threshold * np.array([np.cos(angle), np.sin(angle)])
        found, _, kept = solver(
            np.vstack([world, probe_world]), np.vstack([pixels, probe_pixel]), threshold, seed
        )
        if found and kept is not None and 60 in set(np.asarray(kept).ravel().tolist()):
            kept_ratios.append(ratio)
    return max(kept_ratios, default=0.0) * threshold


def noisy(rng, shift=None, outliers=0.3, noise=1.0):
    world, pixels = scene(rng, 60)
    pixels = pixels + rng.normal(0, noise, pixels.shape)
    wrong = rng.choice(60, round(outliers * 60), replace=False)
    if shift is None:
        for i in wrong:
            while True:
                candidate = rng.uniform([0, 0], [127, 95])
                if np.linalg.norm(candidate - pixels[i]) >= 20:
                    pixels[i] = candidate
                    break
    else:
        pixels[wrong] += shift
    return world, pixels


def translation_mm(tvec) -> float:
    return 1e3 * float(np.linalg.norm(np.asarray(tvec).ravel()))


def main() -> None:
    print("1. the inlier cut applied (largest kept probe residual / threshold)")
    for t in (2.0, 10.0, 50.0):
        r_cut = inlier_cut(ransac, t)
        m_cut = inlier_cut(magsac, t)
        print(
            f"   threshold {t:5.1f} px: RANSAC keeps up to {r_cut:6.2f} px ({r_cut / t:.2f} x), "
            f"MAGSAC++ up to {m_cut:6.2f} px ({m_cut / t:.2f} x)"
        )
    default = {v: k for k, v in POLISHERS.items()}[int(cv2.UsacParams().final_polisher)]
    print(
        f"2. final_polisher (default {default}, "
        f"{cv2.UsacParams().final_polisher_iterations} iterations): 1 px noise, 30 % uniform "
        "outliers, 10 seeds; median translation error and the largest difference in t "
        "between polishers on one seed"
    )
    for max_px in (10.0, 50.0):
        poses = {name: [] for name in POLISHERS}
        for seed in range(10):
            world, pixels = noisy(np.random.default_rng(seed))
            for name, value in POLISHERS.items():
                poses[name].append(
                    np.asarray(magsac(world, pixels, max_px, seed, value)[1]).ravel()
                )
            poses.setdefault("(not set)", []).append(
                np.asarray(magsac(world, pixels, max_px, seed)[1]).ravel()
            )
        unset = np.array(poses.pop("(not set)"))
        stacked = np.array(list(poses.values()))  # (polishers, seeds, 3)
        spread = 1e3 * float(np.abs(stacked - stacked[:1]).max())
        median = np.median([translation_mm(t) for t in poses["COV_POLISHER"]])
        differ = int((np.abs(unset - stacked[3]).max(axis=1) > 1e-9).sum())
        print(
            f"   max {max_px:4.0f} px: median error {median:6.1f} mm with any polisher set, "
            f"largest difference between them {spread:.3g} mm; left unset: median "
            f"{np.median([translation_mm(t) for t in unset]):6.1f} mm, {differ} of 10 seeds "
            "differ from COV_POLISHER set explicitly"
        )
    print("3. is MAGSAC++'s pose already polished? LM on its inliers afterwards, 10 seeds")
    for max_px in (10.0, 50.0):
        before, after = [], []
        for seed in range(10):
            world, pixels = noisy(np.random.default_rng(seed))
            found, rvec, tvec, kept = _magsac_full(world, pixels, max_px, seed)
            kept = np.asarray(kept).ravel()
            before.append(translation_mm(tvec))  # LM refines rvec, tvec in place
            _, refined = cv2.solvePnPRefineLM(
                world[kept], pixels[kept], K, None, rvec.copy(), tvec.copy()
            )
            after.append(translation_mm(refined))
        print(
            f"   max {max_px:4.0f} px: as returned {np.median(before):6.1f} mm, "
            f"after LM on its inliers {np.median(after):6.1f} mm"
        )
    print("4. structured outliers: 30 % shifted by one 25 px vector; median of 10 seeds")
    for label, solver, t in (
        ("MAGSAC++ max", magsac, 10.0),
        ("MAGSAC++ max", magsac, 50.0),
        ("RANSAC tau", ransac, 10.0),
        ("RANSAC tau", ransac, 50.0),
    ):
        errors = []
        for seed in range(10):
            rng = np.random.default_rng(100 + seed)
            world, pixels = noisy(rng, shift=np.array([25.0, 0.0]))
            found, tvec, _ = solver(world, pixels, t, seed)
            errors.append(translation_mm(tvec) if found else np.inf)
        print(f"   {label} {t:4.0f} px: {np.median(errors):7.1f} mm")


if __name__ == "__main__":
    main()
