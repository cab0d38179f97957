"""The shipped five-robot model (package data) loads through the platform and beats random
configurations on every robot: ``robossl experiment=ggik/shipped_multi_robot`` run the way a
user runs it, the real CLI from a folder outside the repository.

The Panda model's ``experiment=ggik/shipped`` runs once in the suite, from installed wheels:
``tests/core/test_wheels.py`` (``assert_shipped_panda_model_beats_random``).
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path


def shipped_run(tmp_path: Path, *overrides: str, experiment: str) -> Path:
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


def test_shipped_multi_robot_model_serves_all_five_robots(tmp_path):
    run_dir = shipped_run(
        tmp_path,
        "evaluators=[ggik_accuracy]",
        "evaluators.ggik.accuracy.num_problems=40",
        experiment="ggik/shipped_multi_robot",
    )
    with open(run_dir / "ggik.accuracy" / "accuracy.csv", newline="") as f:
        mean = {row["robot"]: float(row["pos_err_mm_mean"]) for row in csv.DictReader(f)}
    for robot in ("ur10", "kuka", "lwa4d", "lwa4p", "panda"):
        assert mean[robot] < 0.6 * mean[f"{robot} (random q)"], robot
