"""``view_match`` for every matcher and the restyled references (section 6.4.4), on a person
preset in a varied studio, through the real CLI."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys


def test_view_match_and_reference_styles_through_the_cli(tmp_path):
    run_dir = tmp_path / "run"
    study = "{num_pairs: 1, presets: [confident_human]}"
    args = [
        "fit=false",
        "simulator=photobot_studio",
        "simulator.vary=true",
        "simulator.ik_samples=16",
        "evaluators=[photobot_view_match,photobot_reference_styles]",
        "evaluators.photobot.view_match.matchers=[sift,oracle]",
        "evaluators.photobot.view_match.steps=1",
        f"evaluators.photobot.view_match.study={study}",
        "evaluators.photobot.reference_styles.matchers=[oracle]",
        "evaluators.photobot.reference_styles.styles=[none,posterise]",
        "evaluators.photobot.reference_styles.steps=1",
        f"evaluators.photobot.reference_styles.study={study}",
        f"hydra.run.dir={run_dir}",
    ]
    env = {**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache"), "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [sys.executable, "-m", "robossl.cli", *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for matcher in ("sift", "oracle"):
        assert f"eval/photobot.view_match/final/{matcher}/keypoint_error_px" in metrics
        assert f"eval/photobot.view_match/sign_p/{matcher}/layout_iou" in metrics
    rows = list(csv.DictReader((run_dir / "photobot.view_match" / "view_match.csv").open()))
    assert {r["scene"] for r in rows} == {"confident_human"}
    assert {(r["matcher"], r["photo"]) for r in rows} == {
        (m, p) for m in ("sift", "oracle") for p in ("initial", "final")
    }
    for style in ("none", "posterise"):
        assert f"eval/photobot.reference_styles/final/{style}/oracle/layout_iou" in metrics
        assert (run_dir / "photobot.reference_styles" / f"{style}_oracle.png").is_file()


def test_the_view_match_evaluator_without_a_simulator_is_refused(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "robossl.cli",
            "fit=false",
            "evaluators=[photobot_view_match]",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        cwd=tmp_path,
        env={**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache")},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode != 0
    assert "simulator" in done.stderr and "Traceback" not in done.stderr
