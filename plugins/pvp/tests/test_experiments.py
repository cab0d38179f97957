"""The PvP experiments compose as documented, and a tiny ``experiment=pvp/quick`` runs end to
end through the real CLI: collect, train, place, ablate, and refuse another model's weights."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import torch

from robossl.checkpoints import write_checkpoint
from robossl.testing import compose_config


def test_quick_experiment_is_cpu_sized():
    cfg = compose_config("experiment=pvp/quick")
    assert cfg.simulator.name == "pvp.dish_rack" and cfg.simulator.image_size == 64
    assert cfg.dataset.name == "pvp.demos" and cfg.model.name == "pvp.bc"
    assert cfg.trainer.accelerator == "cpu" and cfg.model.width == 16
    assert cfg.evaluators.pvp.placing.name == "pvp.placing"
    assert cfg.evaluators.pvp.collection.name == "pvp.collection"
    assert cfg.monitor == "val/loss"
    assert cfg.optimized_metric == "eval/pvp.placing/success_rate"


def test_dish_rack_experiment_has_the_dissertations_sizes():
    cfg = compose_config("experiment=pvp/dish_rack", "model.head=gaussian", "dataset.noise=false")
    assert cfg.dataset.num_demos == 128 and cfg.simulator.image_size == 128
    assert cfg.model.width == 64 and cfg.model.head == "gaussian" and not cfg.dataset.noise
    assert cfg.evaluators.pvp.placing.num_rollouts == 30
    collection = cfg.evaluators.pvp.collection
    assert collection.num_runs * collection.cycles_per_run == 128  # cycles per setting
    assert list(collection.contacts) == ["pad_pairs", "objects_own", "stiff_contact"]
    assert cfg.trainer.accelerator == "gpu"


def test_table_setting_experiment_has_the_dissertations_sizes_and_picks_both_objects():
    cfg = compose_config("experiment=pvp/table_setting", "dataset.noise=false")
    assert cfg.simulator.name == "pvp.table_setting" and cfg.simulator.image_size == 128
    assert cfg.dataset.num_demos == 128 and not cfg.dataset.noise
    assert cfg.model.width == 64 and cfg.model.head == "gmm"
    # the scene has no plate to place (its plate is a support): every pick names "objects"
    assert cfg.dataset.target == "objects"
    assert cfg.evaluators.pvp.placing.target == cfg.evaluators.pvp.collection.target == "objects"
    assert cfg.evaluators.pvp.placing.num_rollouts == 30
    collection = cfg.evaluators.pvp.collection
    assert collection.num_runs * collection.cycles_per_run == 128
    assert cfg.trainer.accelerator == "gpu"


def test_table51_cpu_sweep_shares_one_demo_set_per_noise_setting():
    # The three training seeds of a Table 5.1 row must read the same collected demos.
    a = compose_config("experiment=pvp/table51_cpu", "seed=0", "model.head=gaussian")
    b = compose_config("experiment=pvp/table51_cpu", "seed=2", "dataset.noise=false")
    assert a.dataset.data_seed == b.dataset.data_seed == 0
    assert a.dataset.noise and not b.dataset.noise and a.model.head == "gaussian"
    assert list(a.evaluators.pvp) == ["placing"] and a.trainer.accelerator == "cpu"


def _robossl(tmp_path, *overrides: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache"), "MUJOCO_GL": "egl"}
    return subprocess.run(
        [sys.executable, "-m", "robossl.cli", "experiment=pvp/quick", *overrides],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_tiny_quick_run_places_and_refuses_another_models_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    tiny = [
        "dataset.num_demos=3",
        "dataset.num_workers=0",
        "dataset.valid_fraction=0.34",
        "trainer.max_epochs=1",
        "evaluators.pvp.placing.num_rollouts=1",
        "evaluators.pvp.placing.max_steps=8",
        "~evaluators.pvp.collection",  # 4 more episodes; the ablation has its own tests
    ]
    done = _robossl(tmp_path, *tiny, f"hydra.run.dir={run_dir}")
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    rate = metrics["eval/pvp.placing/success_rate"]
    assert 0.0 <= rate <= 1.0 and metrics["eval/pvp.placing/rollouts"] == 1
    assert not any(key.startswith("eval/pvp.collection/") for key in metrics)
    assert (run_dir / "pvp.placing" / "placing.csv").is_file()
    assert list((run_dir / "pvp.placing").glob("rollout_*.png"))

    foreign = tmp_path / "foreign.ckpt"
    write_checkpoint({"state_dict": {"encoder.weight": torch.zeros(3, 3)}}, foreign)
    refused = _robossl(tmp_path, *tiny, f"ckpt={foreign}", f"hydra.run.dir={tmp_path / 'ev'}")
    assert refused.returncode != 0
    assert "Traceback" not in refused.stderr
    assert str(foreign) in refused.stderr and "BCPolicy" in refused.stderr


def test_a_target_no_episode_can_hold_is_refused_before_any_demo(tmp_path):
    run_dir = tmp_path / "run"
    refused = _robossl(tmp_path, "evaluators.pvp.placing.target=mug", f"hydra.run.dir={run_dir}")
    assert refused.returncode != 0 and "Traceback" not in refused.stderr
    assert "`evaluators.pvp.placing`" in refused.stderr and "'mug'" in refused.stderr
    assert "'<colour> <kind>'" in refused.stderr
    assert not (tmp_path / "cache").exists() and not (run_dir / "checkpoints").exists()
