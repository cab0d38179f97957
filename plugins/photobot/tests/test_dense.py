"""Dense descriptors learned from the robot's own views: correspondences from depth and poses,
the pixelwise contrastive loss, the matcher, and training through the real CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_photobot.camera import intrinsics, look_at, project
from robossl_photobot.dense.loss import pixelwise_contrastive_loss
from robossl_photobot.dense.matcher import DenseMatcher, dense_matcher, load_dense
from robossl_photobot.dense.net import DescriptorNet
from robossl_photobot.dense.pairs import sample_pixel_pairs
from robossl_photobot.evaluators.pairs import feature_matcher


def _plane_views(height=48, width=64):
    """Two cameras looking at the plane z = 0 from 1 m and from 1 m shifted 5 cm in x."""
    K = intrinsics(58.0, height, width)
    T_a = look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], up=(0, 1, 0))
    T_b = look_at([0.05, 0.0, 1.0], [0.05, 0.0, 0.0], up=(0, 1, 0))
    depth = np.ones((height, width), np.float32)  # fronto-parallel: depth is 1 m everywhere
    return K, T_a, T_b, depth


def test_matches_are_where_the_surface_point_projects_and_non_matches_are_not():
    K, T_a, T_b, depth = _plane_views()
    pairs = sample_pixel_pairs(depth, T_a, depth, T_b, K, np.random.default_rng(0), matches=200)
    width = depth.shape[1]
    assert 100 < len(pairs.match_a) <= 200
    ua, va = pairs.match_a % width, pairs.match_a // width
    world = np.stack([(ua - K[0, 2]) / K[0, 0], (va - K[1, 2]) / K[1, 1]], 1)  # on the plane
    world = np.c_[world * [1, -1] if T_a[1, 1] < 0 else world, np.zeros(len(world))]
    uv_b, _ = project(world, K, T_b)
    ub, vb = pairs.match_b % width, pairs.match_b // width
    assert np.abs(np.stack([ub, vb], 1) - uv_b).max() <= 0.5 + 1e-6  # rounded to a pixel
    # a 5 cm shift at 1 m is a shift along u only
    assert np.all(vb == va) and np.all(ub < ua)
    true_b = dict(zip(pairs.match_a.tolist(), pairs.match_b.tolist(), strict=True))
    offsets = [
        np.hypot(b % width - true_b[a] % width, b // width - true_b[a] // width)
        for a, b in zip(pairs.non_a.tolist(), pairs.non_b.tolist(), strict=True)
    ]
    assert len(offsets) > 10 * len(pairs.match_a) and min(offsets) >= 4.0


def test_no_depth_gives_no_pairs():
    K, T_a, T_b, depth = _plane_views()
    empty = sample_pixel_pairs(0 * depth, T_a, depth, T_b, K, np.random.default_rng(0))
    assert len(empty.match_a) == len(empty.non_a) == 0


def test_the_loss_pulls_matches_together_and_pushes_only_hard_non_matches():
    a = torch.zeros(2, 1, 3)
    b = torch.zeros(2, 1, 3)
    b[0, 0, 2] = 1.0  # pixel 2 of B is 1.0 away from everything in A, beyond the 0.5 margin
    idx = torch.tensor
    same = pixelwise_contrastive_loss(a, b, idx([0]), idx([0]), idx([0, 0]), idx([1, 2]))
    assert same.match == 0  # identical descriptors
    # non-match to pixel 1 is at distance 0 (hinge 0.25), to pixel 2 beyond the margin (0):
    # averaged over the one hard non-match, not over both
    assert same.non_match == pytest.approx(0.25, abs=1e-5) and same.hard_share == pytest.approx(0.5)
    far = pixelwise_contrastive_loss(a, b, idx([0]), idx([2]), idx([0]), idx([2]))
    assert far.match == pytest.approx(1.0) and far.non_match == 0


def test_the_matcher_pairs_an_image_with_itself_and_never_the_padding():
    torch.manual_seed(0)
    image = np.random.default_rng(0).integers(30, 255, (48, 64, 3), dtype=np.uint8)
    image[:, :12] = 0  # padding, as pad_reference adds
    matcher = DenseMatcher(DescriptorNet(width=8))
    matches = matcher.match(image, image, k=10)
    assert 0 < len(matches) <= 10
    np.testing.assert_array_equal(matches.points_a, matches.points_b)
    assert (matches.points_a[:, 0] >= 12).all()


def test_without_shipped_weights_the_default_says_how_to_get_some(tmp_path, monkeypatch):
    import robossl_photobot.dense.matcher as module

    monkeypatch.setattr(module, "SHIPPED", tmp_path / "weights" / "dense.ckpt")
    with pytest.raises(ConfigError, match=r"dense_weights=shipped.*no dense\.ckpt.*photobot/dense"):
        feature_matcher("dense", "random", 48, 0)  # the default never falls back to random


def test_missing_weights_say_what_to_do(tmp_path):
    with pytest.raises(ConfigError, match=r"dense_weights=.*no such file.*photobot/dense"):
        load_dense(tmp_path / "absent.ckpt")
    with pytest.raises(ConfigError, match=r"dense_weights=.*no such file"):
        feature_matcher("dense", "random", 48, 0, dense_weights=str(tmp_path / "absent.ckpt"))


def _robossl(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    robossl = Path(sys.executable).with_name("robossl")
    return subprocess.run(
        [str(robossl), *args], cwd=cwd, capture_output=True, text=True, timeout=900
    )


@pytest.mark.slow
def test_training_through_the_cli_feeds_the_matcher_and_exports_the_shipped_form(tmp_path):
    run_dir, cache = tmp_path / "run", tmp_path / "cache"
    quick = ["experiment=photobot/dense_quick", f"paths.cache_dir={cache}"]
    result = _robossl(*quick, f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert {"train/loss", "val/loss", "val/match_error_px", "train/hard_share"} <= set(metrics)
    last = run_dir / "checkpoints" / "last.ckpt"
    matcher = feature_matcher("dense", "random", 48, 0, dense_weights=str(last))
    assert isinstance(matcher, DenseMatcher)

    shipped = tmp_path / "dense.ckpt"
    result = _robossl("photobot", "export-dense", str(last), str(shipped), cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert shipped.with_name("dense.ckpt.sha256").is_file()
    small, full = load_dense(shipped), load_dense(last)
    assert all(torch.equal(small.state_dict()[k], v) for k, v in full.state_dict().items())
    assert shipped.stat().st_size < last.stat().st_size  # no optimiser state

    # the renders are cached: a resumed run trains on, it does not render again
    result = _robossl("resume", str(run_dir), "trainer.max_steps=12", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads((run_dir / "metrics.json").read_text())["train/loss"] > 0
    assert dense_matcher(str(shipped)).net.dim == 16

    # selectable like the other matchers in the evaluators
    scored = tmp_path / "scored"
    result = _robossl(
        "fit=false",
        "simulator=photobot_studio",
        "simulator.ik_samples=16",
        "evaluators=[photobot_correspondences]",
        "evaluators.photobot.correspondences.matchers=[dense]",
        f"evaluators.photobot.correspondences.dense_weights={shipped}",
        "evaluators.photobot.correspondences.num_pairs=1",
        "evaluators.photobot.correspondences.study.image_size=48",
        "evaluators.photobot.correspondences.study.width=64",
        "evaluators.photobot.correspondences.study.reference_size=48",
        "evaluators.photobot.correspondences.study.reference_width=64",
        f"paths.cache_dir={cache}",
        f"hydra.run.dir={scored}",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    table = (scored / "photobot.correspondences" / "correspondences.md").read_text()
    assert "dense" in table
