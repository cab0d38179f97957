"""Runs that stop and runs that are resumed behave as on a cluster.

``last.ckpt`` is the latest state whatever the monitored metric did: each test monitors
``val/loss`` with ``monitor_mode=max``, so the best epoch is the first and every later one
is "worse", the case where a best-only ``last.ckpt`` used to send a resume back in time.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import torch
from cli_runner import ROBOSSL, env_with, robossl
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

WORSENING = ["experiment=coretest/quick", "dataset.num_samples=600", "monitor_mode=max"]
BATCHES_PER_EPOCH = 4  # 480 training samples in batches of 128


def state(path: Path) -> tuple[int, int]:
    checkpoint = torch.load(path, weights_only=True)
    return checkpoint["epoch"], checkpoint["global_step"]


def train_loss_steps(run_dir: Path) -> list[int]:
    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    return [s.step for s in events.Scalars("train/loss")]


@pytest.fixture(scope="module")
def finished(plugin_site, tmp_path_factory) -> Path:
    """A 3-epoch run whose best epoch is its first."""
    cwd = tmp_path_factory.mktemp("finished")
    run_dir = cwd / "run"
    result = robossl(
        [*WORSENING, "trainer.max_epochs=3", f"hydra.run.dir={run_dir}"], cwd, plugin_site
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return run_dir


def test_last_is_the_latest_epoch_and_a_resume_matches_an_uninterrupted_run(
    finished, plugin_site, tmp_path
):
    assert state(finished / "checkpoints" / "best.ckpt")[0] == 0
    assert state(finished / "checkpoints" / "last.ckpt") == (2, 3 * BATCHES_PER_EPOCH)
    run_dir = tmp_path / "extended"
    shutil.copytree(finished, run_dir)
    result = robossl(["resume", str(run_dir), "trainer.max_epochs=5"], tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    # continued after epoch 2 (not the best, epoch 0): 5 epochs' steps in all, once each
    assert state(run_dir / "checkpoints" / "last.ckpt") == (4, 5 * BATCHES_PER_EPOCH)
    steps = train_loss_steps(run_dir)
    assert len(steps) == len(set(steps)) == 5


def test_resuming_a_finished_run_changes_nothing(finished, plugin_site, tmp_path):
    before = {p: p.read_bytes() for p in finished.rglob("*") if p.is_file()}
    result = robossl(["resume", str(finished)], tmp_path, plugin_site)
    assert result.returncode == 0
    assert "nothing to resume" in result.stdout
    assert {p: p.read_bytes() for p in finished.rglob("*") if p.is_file()} == before


@pytest.mark.slow
def test_a_corrupt_checkpoint_is_the_same_clear_error_everywhere(finished, plugin_site, tmp_path):
    run_dir = tmp_path / "corrupt"
    shutil.copytree(finished, run_dir)
    (run_dir / "metrics.json").unlink()  # as if killed before it finished
    (run_dir / "checkpoints" / "last.ckpt").write_bytes(b"\x80\x02 half a pickle")
    text_file = tmp_path / "notes.txt"
    text_file.write_text("not a checkpoint")
    cases = [
        (["resume", str(run_dir)], "is damaged"),  # no longer matches its .sha256
        ([*WORSENING, f"ckpt={text_file}"], "has no checksum file"),
    ]
    for args, why in cases:
        result = robossl(args, tmp_path, plugin_site)
        assert result.returncode != 0
        assert why in result.stderr and "Checkpoint" in result.stderr
        assert "Traceback" not in result.stderr and "weights_only" not in result.stderr


def wait_for_saved_epoch(path: Path, epoch: int, proc: subprocess.Popen, log: Path) -> None:
    """Return once ``path`` holds a state of ``epoch`` or later (saves are atomic renames).

    An event, not a duration: however loaded the machine, the signal that follows lands
    after that save. The deadline only ends a run that hangs.
    """
    deadline = time.monotonic() + 900
    while not (path.is_file() and state(path)[0] >= epoch):
        assert proc.poll() is None, f"the run ended early:\n{log.read_text()[-3000:]}"
        assert time.monotonic() < deadline, f"no epoch-{epoch} save in 900 s"
        time.sleep(0.1)


def test_sigterm_stops_the_sweep_saves_a_resumable_checkpoint_and_exits_nonzero(
    plugin_site, tmp_path
):
    sweep = tmp_path / "preempted"
    args = ["-m", *WORSENING, "dataset.num_samples=4000", "trainer.max_epochs=400", "seed=0,1"]
    log = tmp_path / "sweep.log"
    with log.open("w") as out:  # a file, not a pipe: a full pipe would block the run
        proc = subprocess.Popen(
            [*ROBOSSL, *args, f"hydra.sweep.dir={sweep}"],
            cwd=tmp_path,
            env=env_with(plugin_site, ROBOSSL_CACHE=str(tmp_path / "cache")),
            stdout=out,
            stderr=subprocess.STDOUT,
            text=True,
        )
    run_dir = sweep / "0"
    last = run_dir / "checkpoints" / "last.ckpt"
    try:
        wait_for_saved_epoch(last, 1, proc, log)  # epoch 1 ended: the run is past its first
        seen = state(last)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=300)
    finally:
        proc.kill()
    output = log.read_text()
    assert proc.returncode == 128 + signal.SIGTERM, output[-3000:]
    assert "stopped by SIGTERM" in output and f"robossl resume {run_dir}" in output
    assert not (sweep / "1").exists()  # the sweep stopped with its job
    epoch, step = state(last)
    assert f"(epoch {epoch}, step {step})" in output  # the message names the state on disk
    assert (epoch, step) >= seen and not (run_dir / "metrics.json").exists()

    result = robossl(
        ["resume", str(run_dir), f"trainer.max_epochs={epoch + 2}"], tmp_path, plugin_site
    )
    assert result.returncode == 0, result.stderr[-3000:]
    per_epoch = 25  # 3200 training samples in batches of 128
    assert state(last) == (epoch + 1, (epoch + 2) * per_epoch)
    steps = train_loss_steps(run_dir)
    assert len(steps) == len(set(steps)) == epoch + 2  # one continuous curve
    assert json.loads((run_dir / "metrics.json").read_text())["eval/coretest.mse/mse"] < 1.0


def test_a_run_stopped_inside_an_epoch_keeps_its_latest_step(run_in_process):
    run_dir = run_in_process(*WORSENING, "trainer.max_epochs=5", "+trainer.max_steps=6")
    assert state(run_dir / "checkpoints" / "last.ckpt") == (1, 6)  # epoch 1, batch 2 of 4
