"""The PhotoBot experiments compose as documented, and a tiny ``experiment=photobot/quick``
runs end to end through the real CLI: gallery generated into the cache, every evaluator's
metrics in ``metrics.json`` and its PNGs written."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from robossl.testing import compose_config

EVALUATORS = ["suggestion", "ransac", "keypoints", "view_match"]


def test_quick_experiment_is_cpu_small_and_trains_nothing():
    cfg = compose_config("experiment=photobot/quick")
    assert cfg.fit is False and cfg.model is None
    assert list(cfg.evaluators.photobot) == EVALUATORS
    assert (
        cfg.evaluators.photobot.suggestion.gallery is None
        and cfg.evaluators.photobot.suggestion.num_images == 12
    )
    assert (
        cfg.evaluators.photobot.ransac.name == "photobot.ransac"
        and cfg.evaluators.photobot.ransac.steps == 4
    )
    study = cfg.evaluators.photobot.ransac.study
    assert study.matcher == "oracle" and study.num_pairs == 2
    assert cfg.optimized_metric == "eval/photobot.view_match/final/sift/keypoint_error_px"
    assert cfg.simulator.name == "photobot.studio" and cfg.simulator.vary is True


def test_paper_experiment_has_the_dissertations_sizes():
    cfg = compose_config("experiment=photobot/paper")
    assert cfg.evaluators.photobot.suggestion.num_images == 75
    ransac = cfg.evaluators.photobot.ransac
    assert (ransac.steps, ransac.study.num_pairs, ransac.repeats) == (8, 6, 3)
    assert "confident_human" in ransac.study.presets and cfg.simulator.vary is True
    assert list(ransac.taus) == [5.0, 10.0, 50.0, 200.0] and ransac.magsac_max_px == 50.0
    assert list(cfg.evaluators.photobot.keypoints.ks) == [10, 20, 30, 40, 50]


def test_simulator_config_names_the_studio_entry_point():
    cfg = compose_config("simulator=photobot_studio", "simulator.image_size=32")
    assert cfg.simulator.name == "photobot.studio" and cfg.simulator.ik_samples == 32


def test_tiny_quick_run_through_the_cli(tmp_path):
    run_dir = tmp_path / "run"
    tiny = [
        "evaluators.photobot.suggestion.num_images=6",
        "evaluators.photobot.suggestion.image_size=48",
        "evaluators.photobot.suggestion.num_queries=6",
        "evaluators.photobot.ransac.study.num_pairs=1",
        "evaluators.photobot.ransac.steps=2",
        "evaluators.photobot.ransac.taus=[10.0]",
        "evaluators.photobot.keypoints.study.num_pairs=1",
        "evaluators.photobot.keypoints.steps=2",
        "evaluators.photobot.keypoints.ks=[10]",
        "evaluators.photobot.view_match.study.num_pairs=1",
        "evaluators.photobot.view_match.steps=2",
    ]
    env = {**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache"), "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "robossl.cli",
            "experiment=photobot/quick",
            *tiny,
            f"hydra.run.dir={run_dir}",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert (
        metrics["eval/photobot.ransac/final_px/magsac_50"]
        < metrics["eval/photobot.ransac/final_px/none"]
    )
    suggestion = {k.split("/", 2)[2]: v for k, v in metrics.items() if "photobot.suggestion" in k}
    recall = suggestion["recall_at_3/embedding"]  # NaN (None) if none answerable
    assert recall is None or 0 <= recall <= 1
    assert suggestion["queries"] + suggestion["unanswerable"] > 0
    assert "eval/photobot.keypoints/final_px/k10" in metrics
    assert "eval/photobot.view_match/final/sift/keypoint_error_px" in metrics
    assert "eval/photobot.view_match/final/oracle/keypoint_error_px" in metrics
    assert "eval/photobot.view_match/sign_p/sift/keypoint_error_px" in metrics
    for key in ("ransac", "keypoints"):
        folder = run_dir / f"photobot.{key}"
        assert (folder / f"{key}.png").is_file() and (folder / "example.png").is_file()
    assert (run_dir / "photobot.view_match" / "sift.png").is_file()
    assert (run_dir / "photobot.view_match" / "view_match_tests.md").is_file()
    rows = (run_dir / "photobot.ransac" / "ransac.csv").read_text()
    assert "mug_and_book" in rows  # the per-scene rows of Fig 6.8
    assert len(list((tmp_path / "cache").glob("photobot-gallery-*/*.png"))) == 6
