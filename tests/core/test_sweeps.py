"""Sweeps and scale-out through the real launchers, sweepers and a DDP strategy."""

from __future__ import annotations

import json
from pathlib import Path

from cli_runner import robossl
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

TINY = ["experiment=coretest/quick", "trainer.max_epochs=1", "dataset.num_samples=300"]


def job_dirs(root: Path) -> list[Path]:
    return sorted(p.parent for p in root.rglob("metrics.json"))


def test_basic_multirun_then_report(plugin_site, tmp_path):
    result = robossl(["-m", *TINY, "seed=0,1", "model.hidden=8,16"], tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    (sweep,) = (tmp_path / "outputs" / "multirun").iterdir()
    assert len(job_dirs(sweep)) == 4
    report = robossl(["report", str(sweep), "--format", "csv"], tmp_path, plugin_site)
    assert report.returncode == 0, report.stderr
    lines = report.stdout.strip().splitlines()
    assert len(lines) == 3  # header + one row per model.hidden value, seeds aggregated
    assert "model.hidden" in lines[0]


def test_joblib_runs_parallel_jobs_in_their_own_dirs(plugin_site, tmp_path):
    args = ["-m", *TINY, "seed=0,1", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Joblib.Parallel" in result.stdout + result.stderr
    dirs = job_dirs(tmp_path / "outputs" / "multirun")
    assert len(dirs) == 2 and dirs[0] != dirs[1]


def test_submitit_local_runs_a_real_job(plugin_site, tmp_path):
    args = ["-m", *TINY, "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"]
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    (job,) = job_dirs(tmp_path / "outputs" / "multirun")
    assert "eval/coretest.mse/mse" in json.loads((job / "metrics.json").read_text())
    assert list((job.parent / ".submitit").rglob("*_log.out"))


def test_optuna_study_optimises_the_metric(plugin_site, tmp_path):
    args = ["hparams_search=coretest_optuna", *TINY, "hydra.sweeper.n_trials=2"]
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    (sweep,) = (tmp_path / "outputs" / "multirun").iterdir()
    best = (sweep / "optimization_results.yaml").read_text()
    values = [
        json.loads((d / "metrics.json").read_text())["eval/coretest.mse/mse"]
        for d in job_dirs(sweep)
    ]
    assert len(values) == 2 and f"{min(values)}"[:6] in best


def test_ddp_spawn_trains_on_two_processes_and_writes_once(plugin_site, tmp_path):
    args = [*TINY, "trainer=ddp_spawn", "trainer.devices=2"]
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    (run,) = job_dirs(tmp_path / "outputs" / "runs")
    assert "world_size=2" in result.stdout + result.stderr or "2 processes" in result.stderr
    acc = EventAccumulator(str(run / "tensorboard"))
    acc.Reload()
    assert len(acc.Scalars("eval/coretest.mse/mse")) == 1
