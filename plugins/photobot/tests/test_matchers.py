"""Matchers on two renders of one MuJoCo scene, scored against depth-and-pose ground truth."""

import mujoco
import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_photobot.camera import intrinsics, opencv_from_mujoco
from robossl_photobot.matchers import (
    DinoMatcher,
    Matcher,
    OracleMatcher,
    SiftMatcher,
    correct_share,
    log_bin,
    transfer_points,
)
from robossl_photobot.vit import build_vit

SIZE = 128
_XML = """
<mujoco>
  <visual><global offwidth="128" offheight="128"/><map znear="0.01" zfar="20"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.9 0.85 0.7" rgb2="0.4 0.35 0.3"
             width="64" height="64"/>
    <material name="floor" texture="grid" texrepeat="6 6"/>
    <texture name="box" type="cube" builtin="checker" rgb1="0.8 0.1 0.1" rgb2="0.1 0.1 0.8"
             width="32" height="32" mark="random" random="0.1" markrgb="1 1 1"/>
    <material name="box" texture="box"/>
    <texture name="ball" type="cube" builtin="gradient" rgb1="0.1 0.8 0.2" rgb2="0.9 0.9 0.1"
             width="32" height="32"/>
    <material name="ball" texture="ball"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom type="plane" size="2 2 0.1" material="floor"/>
    <geom type="box" pos="0.1 0.05 0.1" size="0.1 0.08 0.1" material="box"/>
    <geom type="sphere" pos="-0.15 0.15 0.08" size="0.08" material="ball"/>
    <geom type="cylinder" pos="-0.05 -0.2 0.06" size="0.05 0.06" rgba="0.9 0.5 0.1 1"/>
    <camera name="a" pos="0.9 -0.9 0.8" xyaxes="1 1 0 -0.4 0.4 1" fovy="45"/>
    <camera name="b" pos="1.1 -0.5 0.75" xyaxes="0.5 1 0 -0.4 0.2 1" fovy="45"/>
  </worldbody>
</mujoco>"""


@pytest.fixture(scope="module")
def scene():
    """RGB, depth (0 where nothing is hit) and OpenCV pose of cameras a and b, and K."""
    model = mujoco.MjModel.from_xml_string(_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    views = {}
    with mujoco.Renderer(model, SIZE, SIZE) as renderer:
        for name in ("a", "b"):
            renderer.update_scene(data, camera=name)
            rgb = renderer.render().copy()
            renderer.enable_depth_rendering()
            renderer.update_scene(data, camera=name)
            depth = renderer.render().astype(np.float32)
            renderer.disable_depth_rendering()
            depth[depth > 10] = 0.0
            camera = model.camera(name).id
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = data.cam_xmat[camera].reshape(3, 3), data.cam_xpos[camera]
            views[name] = (rgb, depth, opencv_from_mujoco(T))
    return views, intrinsics(45.0, SIZE, SIZE)


def _share(scene, matches):
    views, K = scene
    (_, depth_a, T_a), (_, depth_b, T_b) = views["a"], views["b"]
    return correct_share(matches, transfer_points(matches.points_a, depth_a, T_a, depth_b, T_b, K))


def test_ground_truth_transfer_is_consistent_both_ways(scene):
    views, K = scene
    (_, depth_a, T_a), (_, depth_b, T_b) = views["a"], views["b"]
    rows, cols = np.mgrid[0:SIZE:5, 0:SIZE:5]
    grid = np.stack([cols.ravel(), rows.ravel()], 1).astype(np.float64)
    in_b = transfer_points(grid, depth_a, T_a, depth_b, T_b, K)
    known = np.isfinite(in_b).all(1)
    assert known.mean() > 0.4
    back = transfer_points(in_b[known], depth_b, T_b, depth_a, T_a, K)
    assert np.nanmedian(np.linalg.norm(back - grid[known], axis=1)) < 0.5


def test_sift_matches_one_scene_from_two_poses(scene):
    views, _ = scene
    matcher = SiftMatcher()
    assert isinstance(matcher, Matcher)
    matches = matcher.match(views["a"][0], views["b"][0], 30)
    share, scored = _share(scene, matches)
    assert 10 <= len(matches) <= 30 and scored >= 8
    assert share > 0.5
    assert len(matcher.match(np.zeros((64, 64, 3), np.uint8), views["b"][0], 30)) == 0


@pytest.mark.slow
def test_dino_matcher_random_tiny_vit(scene):
    """Even random weights give keys that match one scene far above chance (a 10 px disc is
    under 2 % of a 128 px image); an image against itself matches exactly."""
    views, _ = scene
    torch.manual_seed(0)
    matcher = DinoMatcher(build_vit("tiny"), stride=4, load_size=SIZE)
    assert matcher.layer == 1
    matches = matcher.match(views["a"][0], views["b"][0], 20)
    assert len(matches) == 20 and matches.points_a.shape == (20, 2)
    assert (matches.points_a >= 0).all() and (matches.points_a < SIZE).all()
    share, scored = _share(scene, matches)
    assert scored >= 10 and share > 0.2
    again = matcher.match(views["a"][0], views["b"][0], 20)
    assert np.array_equal(again.points_b, matches.points_b)  # K-means is seeded
    itself = matcher.match(views["a"][0], views["a"][0], 10)
    assert len(itself) == 10 and np.array_equal(itself.points_a, itself.points_b)
    half = matcher.match(views["a"][0][::2, ::2], views["a"][0], 10)  # any size in
    assert (half.points_a < SIZE / 2).all()


def test_patch_coordinates_map_back_to_the_original_image():
    torch.manual_seed(0)
    matcher = DinoMatcher(build_vit("tiny"), stride=4, load_size=64)
    dense = matcher.dense(np.zeros((128, 256, 3), np.uint8))
    assert dense.grid == (15, 31) and dense.descriptors.shape == (15 * 31, 96 * 17)
    # patch (0, 0) covers resized pixels 0..7, centre 3.5 -> original 7.5; last column 30
    pixels = matcher.pixels(dense, np.array([0, 30, 15 * 31 - 1]))
    assert np.allclose(pixels, [[7.5, 7.5], [247.5, 7.5], [247.5, 119.5]])


def test_log_binning_has_17_bins_and_averages_neighbourhoods():
    keys = torch.arange(5 * 7, dtype=torch.float32)[:, None]  # one channel: its index
    binned = log_bin(keys, (5, 7))
    assert binned.shape == (35, 17)
    centre = 2 * 7 + 3  # (row 2, col 3)
    assert binned[centre, 4] == centre  # the finest scale's middle bin is the patch itself
    assert binned[centre, 0] == centre - 7 - 1  # up-left neighbour
    # coarse bin right of the centre: mean of the 3x3 window at col 6, clipped to 3x2
    assert binned[centre, 9 + 4] == pytest.approx(
        float(np.mean([[r * 7 + c] for r in (1, 2, 3) for c in (5, 6)]))
    )


def test_oracle_has_the_outlier_rate_it_is_given():
    rng = np.random.default_rng(0)
    truth_a = rng.uniform(0, 100, (200, 2))
    truth_b = truth_a + 3.0

    def truth(image_a, image_b):
        return truth_a, truth_b

    image = np.zeros((100, 100, 3), np.uint8)
    matcher = OracleMatcher(truth, outlier_rate=0.3, random_state=1)
    matches = matcher.match(image, image, 50)
    error = np.linalg.norm(matches.points_b - (matches.points_a + 3.0), axis=1)
    assert len(matches) == 50 and (error >= 20).sum() == 15 and (error < 1e-9).sum() == 35
    clean = OracleMatcher(truth, outlier_rate=0.0).match(image, image, 500)
    assert len(clean) == 200
    with pytest.raises(ConfigError):
        OracleMatcher(truth, outlier_rate=1.5)


def test_oracle_noise_has_the_sigma_it_is_given_and_decoys_place_the_outliers():
    rng = np.random.default_rng(0)
    truth_a = rng.uniform(0, 100, (400, 2))

    def truth(image_a, image_b):
        return truth_a, truth_a + 3.0

    image = np.zeros((100, 100, 3), np.uint8)
    noisy = OracleMatcher(truth, noise_px=2.0, random_state=2).match(image, image, 400)
    offsets = noisy.points_b - (noisy.points_a + 3.0)
    assert offsets.std() == pytest.approx(2.0, rel=0.1) and abs(offsets.mean()) < 0.2

    def decoys(points):  # a same-class copy 40 px to the right, none for the left half
        return np.where(points[:, :1] > 50, points + [40.0, 0.0], np.nan)

    matcher = OracleMatcher(truth, outlier_rate=0.5, decoys=decoys, random_state=3)
    matches = matcher.match(image, image, 100)
    shift = matches.points_b - matches.points_a
    on_copy = np.isclose(shift, [40.0, 0.0]).all(1)
    true = np.isclose(shift, [3.0, 3.0]).all(1)
    assert on_copy.sum() > 10 and (matches.points_a[on_copy, 0] > 50).all()
    assert true.sum() == 50 and (on_copy | true).sum() < 100  # the rest: random pixels
    with pytest.raises(ConfigError, match="noise_px"):
        OracleMatcher(truth, noise_px=-1.0)
