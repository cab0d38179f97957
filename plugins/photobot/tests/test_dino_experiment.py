"""DINO training through the runner: ``experiment=photobot/dino`` composes the documented
recipe, and a tiny run saves checkpoints, TensorBoard curves and the validation loss, resumes
with ``ckpt=last``, and leaves a ``last.ckpt`` the correspondence evaluators load."""

from __future__ import annotations

import json

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from robossl.checkpoints import read_checkpoint
from robossl.runner import run
from robossl.testing import compose_config
from robossl_photobot.evaluators.pairs import feature_matcher
from robossl_photobot.matchers import DinoMatcher


def test_the_dino_experiment_is_the_documented_recipe():
    cfg = compose_config("experiment=photobot/dino")
    assert (cfg.model.name, cfg.dataset.name) == ("photobot.dino", "photobot.renders")
    data = cfg.dataset
    assert (data.num_images, data.image_size, data.width, data.batch_size) == (600, 96, 128, 16)
    assert cfg.trainer.max_steps == 700 and cfg.model.lr == 2e-4 and cfg.model.hue == 0.0
    assert cfg.monitor is None and cfg.fit is True
    quick = compose_config("experiment=photobot/dino_quick")
    assert quick.trainer.max_steps == 40 and quick.dataset.num_images == 16


TINY = [
    "experiment=photobot/dino_quick",
    "dataset.num_images=4",
    "dataset.val_images=2",
    "dataset.image_size=48",
    "dataset.batch_size=2",  # 2 steps per epoch
    "model.local_crops=1",
]


def _run(tmp_path, *overrides: str) -> None:
    paths = [f"paths.output_dir={tmp_path / 'run'}", f"paths.cache_dir={tmp_path / 'cache'}"]
    run(compose_config(*TINY, *overrides, *paths))


def _scalars(run_dir, tag: str) -> list[int]:
    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    return [event.step for event in events.Scalars(tag)]


@pytest.mark.slow
def test_a_tiny_run_checkpoints_logs_resumes_and_feeds_the_matcher(tmp_path):
    _run(tmp_path, "trainer.max_steps=4")
    run_dir = tmp_path / "run"
    last = run_dir / "checkpoints" / "last.ckpt"
    state = read_checkpoint(last)
    assert (state["epoch"], state["global_step"]) == (1, 4)
    assert not (run_dir / "checkpoints" / "best.ckpt").exists()  # monitor: null
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert {"train/loss", "val/loss", "val/teacher_usage"} <= set(metrics)
    assert len(_scalars(run_dir, "val/loss")) == 2  # once per epoch
    assert _scalars(run_dir, "train/lr")

    _run(tmp_path, "trainer.max_steps=6", "ckpt=last")
    state = read_checkpoint(last)
    assert state["global_step"] == 6
    steps = _scalars(run_dir, "train/lr")
    assert len(steps) == len(set(steps)) and max(steps) >= 4  # continued, not restarted

    matcher = feature_matcher("dino", str(last), 48, seed=0)
    assert isinstance(matcher, DinoMatcher)
    teacher = {
        key.removeprefix("teacher.backbone."): value
        for key, value in state["state_dict"].items()
        if key.startswith("teacher.backbone.")
    }
    loaded = matcher.model.state_dict()
    assert teacher.keys() == loaded.keys()
    assert all(torch.equal(teacher[key], loaded[key]) for key in teacher)
