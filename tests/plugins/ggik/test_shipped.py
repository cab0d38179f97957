"""The shipped models in ``data/ggik/`` load through the platform and beat random configurations.

This is ``robossl experiment=ggik/shipped`` (the second half of ``make demo``) run the way a
user runs it: the real CLI from the repository root, the checkpoint path from the config.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def shipped_run(tmp_path: Path, *overrides: str) -> dict[str, float]:
    run_dir = tmp_path / "run"
    env = dict(os.environ, ROBOSSL_CACHE=str(tmp_path / "cache"), OMP_NUM_THREADS="1")
    args = ["experiment=ggik/shipped", f"hydra.run.dir={run_dir}", *overrides]
    result = subprocess.run(
        [sys.executable, "-m", "robossl.cli", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads((run_dir / "metrics.json").read_text())


def test_shipped_panda_model_is_far_closer_than_random_configurations(tmp_path):
    m = shipped_run(tmp_path, "evaluators.accuracy.num_problems=100")
    assert m["eval/accuracy/pos_err_mm_mean"] < 0.4 * m["eval/accuracy/random/pos_err_mm_mean"]
    assert m["eval/accuracy/rot_err_deg_mean"] < 0.2 * m["eval/accuracy/random/rot_err_deg_mean"]
    # trained inside the datasheet limits, its samples respect them far more often than chance
    within = m["eval/joint_limits/within_limits_rate"]
    assert within > 3 * m["eval/joint_limits/uniform_within_rate"]
