"""The privileged dense variant: cross-instance pairs matched by the simulator's object frames,
the saliency head they train, and the matcher keeping its matches where that head says."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from robossl.errors import ConfigError
from robossl_photobot.dense.cross_instance import render_cross_instance
from robossl_photobot.dense.matcher import DenseMatcher, export_dense, load_dense
from robossl_photobot.dense.net import DescriptorNet
from robossl_photobot.evaluators.pairs import feature_matcher


@pytest.mark.slow
def test_cross_instance_matches_join_subject_pixels_of_two_different_scenes():
    views = render_cross_instance(2, 2, seed=3, image_size=48, width=64, matches=256)
    assert views.match_a.shape == (2, 2, 2, 256)
    found = views.match_a >= 0
    assert (found == (views.match_b >= 0)).all()
    assert found.sum(-1).min() > 0  # every view pair shares some subject
    for p in range(2):
        assert not np.array_equal(views.a.rgb[p, 0], views.b.rgb[p, 0])  # other room, instances
        for i in range(2):
            for j in range(2):
                a = views.match_a[p, i, j][found[p, i, j]]
                b = views.match_b[p, i, j][found[p, i, j]]
                assert views.masks[p, 0, i].ravel()[a].all()  # on a subject in scene a
                assert views.masks[p, 1, j].ravel()[b].all()  # and where it lands in scene b
    # the masks leave out the room, the table and the arm
    assert 0 < views.masks.mean() < 0.6


def _with_saliency_bias(bias: float) -> DescriptorNet:
    torch.manual_seed(0)
    net = DescriptorNet(width=8, saliency=True)
    with torch.no_grad():
        net.head.weight[net.dim].zero_()
        net.head.bias[net.dim] = bias
    return net


def test_the_matcher_keeps_only_pairs_the_saliency_head_marks():
    image = np.random.default_rng(0).integers(30, 255, (48, 64, 3), dtype=np.uint8)
    nothing = DenseMatcher(_with_saliency_bias(-10.0)).match(image, image, k=10)
    assert len(nothing) == 0
    everything = DenseMatcher(_with_saliency_bias(10.0)).match(image, image, k=10)
    assert 0 < len(everything) <= 10
    np.testing.assert_array_equal(everything.points_a, everything.points_b)


def test_a_network_without_the_head_describes_as_before():
    torch.manual_seed(0)
    net = DescriptorNet(width=8)
    descriptors, saliency = net.describe(torch.rand(1, 3, 24, 32))
    assert saliency is None and descriptors.shape == (1, 16, 24, 32)


@pytest.mark.slow
def test_privileged_training_through_the_cli_logs_both_errors_and_the_matcher_reads_the_head(
    tmp_path,
):
    run_dir = tmp_path / "run"
    robossl = Path(sys.executable).with_name("robossl")
    result = subprocess.run(
        [
            str(robossl),
            "experiment=photobot/dense_quick",
            "dataset.cross_instance_pairs=2",
            "model.saliency_weight=1",
            f"paths.cache_dir={tmp_path / 'cache'}",
            f"hydra.run.dir={run_dir}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert {"val/match_error_px", "val/cross_match_error_px", "train/saliency"} <= set(metrics)
    last = run_dir / "checkpoints" / "last.ckpt"
    assert load_dense(last).saliency
    # privileged weights are only ever scored under their own name
    assert isinstance(feature_matcher("dense_privileged", "random", 48, 0, str(last)), DenseMatcher)
    with pytest.raises(ConfigError, match=r"privileged descriptors.*matcher `dense_privileged`"):
        feature_matcher("dense", "random", 48, 0, dense_weights=str(last))
    shipped = tmp_path / "dense.ckpt"
    export_dense(last, shipped)
    with pytest.raises(ConfigError, match=r"matcher `dense_privileged`"):
        load_dense(shipped, privileged=False)


def test_self_supervised_weights_are_refused_as_privileged(tmp_path):
    from robossl.checkpoints import write_checkpoint

    net = DescriptorNet(width=8)
    state = {f"net.{k}": v for k, v in net.state_dict().items()}
    path = write_checkpoint(
        {"state_dict": state, "hyper_parameters": {"dim": 16, "width": 8}}, tmp_path / "w.ckpt"
    )
    assert not load_dense(path, privileged=False).saliency
    with pytest.raises(ConfigError, match=r"self-supervised descriptors.*matcher `dense`"):
        load_dense(path, privileged=True)


@pytest.mark.slow
def test_any_checkpoint_is_scored_within_and_across_scenes(tmp_path):
    import importlib.util

    from robossl.checkpoints import write_checkpoint
    from robossl_photobot.dense.model import DenseModel

    script = Path(__file__).resolve().parents[1] / "scripts" / "dense_validate.py"
    spec = importlib.util.spec_from_file_location("dense_validate", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    model = DenseModel(width=8)  # untrained, self-supervised: no cross pairs of its own
    body = {"state_dict": model.state_dict(), "hyper_parameters": dict(model.hparams)}
    path = write_checkpoint(body, tmp_path / "w.ckpt")
    sizes = dict(num_scenes=2, views_per_scene=2, image_size=48, width=64, val_scenes=1)
    metrics = module.validate(str(path), 1, str(tmp_path / "cache"), **sizes)
    assert metrics["val/match_error_px"] >= 0 and metrics["val/cross_match_error_px"] > 0
