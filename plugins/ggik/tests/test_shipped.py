"""The shipped models (package data) load through the platform and beat random configurations.

This is ``robossl experiment=ggik/shipped`` (the second half of ``make demo``) run the way a
user runs it: the real CLI, from a folder outside the repository, the weights named by
``model.pretrained`` and found inside the installed package.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path


def shipped_run(tmp_path: Path, *overrides: str, experiment: str = "ggik/shipped") -> Path:
    """Run a shipped-model experiment with overrides; returns its run dir."""
    run_dir = tmp_path / "run"
    env = dict(os.environ, ROBOSSL_CACHE=str(tmp_path / "cache"), OMP_NUM_THREADS="1")
    args = [f"experiment={experiment}", f"hydra.run.dir={run_dir}", *overrides]
    result = subprocess.run(
        [sys.executable, "-m", "robossl.cli", *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return run_dir


def test_shipped_panda_model_is_far_closer_than_random_configurations(tmp_path):
    run_dir = shipped_run(tmp_path, "evaluators.accuracy.num_problems=100")
    m = json.loads((run_dir / "metrics.json").read_text())
    ours, rand = "eval/accuracy/", "eval/accuracy/random/"
    assert m[ours + "pos_err_mm_mean"] < 0.5 * m[rand + "pos_err_mm_mean"]
    assert m[ours + "pos_err_mm_min"] < 0.5 * m[rand + "pos_err_mm_min"]  # best of 32 samples
    assert m[ours + "rot_err_deg_mean"] < 0.5 * m[rand + "rot_err_deg_mean"]
    # trained inside the datasheet limits, its samples respect them more often than chance
    within = m["eval/joint_limits/within_limits_rate"]
    assert within > 1.5 * m["eval/joint_limits/uniform_within_rate"]


def test_shipped_multi_robot_model_serves_all_five_robots(tmp_path):
    run_dir = shipped_run(
        tmp_path,
        "evaluators=[ggik_accuracy]",
        "evaluators.accuracy.num_problems=40",
        experiment="ggik/shipped_multi_robot",
    )
    with open(run_dir / "accuracy" / "accuracy.csv", newline="") as f:
        mean = {row["robot"]: float(row["pos_err_mm_mean"]) for row in csv.DictReader(f)}
    for robot in ("ur10", "kuka", "lwa4d", "lwa4p", "panda"):
        assert mean[robot] < 0.6 * mean[f"{robot} (random q)"], robot
