"""Lbar_train (eq. 3.20) through the runner: a real tiny pendulum run saves each checkpoint's own
value through the core's after-fit hook, and a run that evaluates or resumes one sees it."""

from __future__ import annotations

import json

import pytest
import torch

from robossl.build import build, build_simulator
from robossl.checkpoints import read_checkpoint
from robossl.runner import run
from robossl.testing import compose_config
from robossl_ssm.structured import StructuredSSM

pytestmark = pytest.mark.slow

TINY = [
    "experiment=ssm/quick",
    "dataset.num_episodes=8",
    "dataset.episode_length=8",
    "dataset.val_fraction=0.25",
    "dataset.batch_size=2",
    "dataset.num_workers=0",
    "model.hidden_size=16",
    "model.num_bases=3",
    "model.kl_warmup_steps=0",
    "monitor_mode=max",  # best.ckpt keeps the first epoch, so it differs from last.ckpt
]


def _run(tmp_path, *overrides: str):
    paths = [f"paths.output_dir={tmp_path / 'run'}", f"paths.cache_dir={tmp_path / 'cache'}"]
    cfg = compose_config(*TINY, *overrides, *paths)
    run(cfg)
    return cfg


def _lbar_by_hand(path, cfg) -> float:
    """The mean reconstruction error over every training frame, of the weights in ``path``."""
    model = StructuredSSM(**{k: v for k, v in cfg.model.items() if k != "name"})
    model.load_state_dict(read_checkpoint(path)["state_dict"])
    available = {
        "seed": cfg.seed,
        "cache_dir": str(cfg.paths.cache_dir),
        "simulator": build_simulator(cfg.simulator),
    }
    data = build("dataset", cfg.dataset, "dataset", available)
    data.setup("fit")
    errors = []
    with torch.no_grad():
        for batch in data.train_dataloader():
            images = batch["image"]
            errors.append(model.reconstruction_error(images, model.encoder(images).mean).flatten())
    return float(torch.cat(errors).mean())


def _lbar(path) -> float:
    return float(read_checkpoint(path)["state_dict"]["reference_error"])


def test_each_checkpoint_keeps_its_own_lbar_and_evaluated_and_resumed_runs_see_it(tmp_path):
    cfg = _run(tmp_path, "evaluators=[]", "trainer.max_epochs=2")
    checkpoints = tmp_path / "run" / "checkpoints"
    best, last = checkpoints / "best.ckpt", checkpoints / "last.ckpt"
    assert read_checkpoint(best)["epoch"] == 0 and read_checkpoint(last)["epoch"] == 1
    assert _lbar(best) == pytest.approx(_lbar_by_hand(best, cfg), rel=1e-4)
    assert _lbar(last) == pytest.approx(_lbar_by_hand(last, cfg), rel=1e-4)
    assert _lbar(best) != pytest.approx(_lbar(last), rel=1e-4)

    # evaluating best.ckpt: the heteroscedastic weighting needs Lbar, which the file carries
    evaluate = tmp_path / "evaluate"
    _run(
        evaluate,
        f"ckpt={best}",
        "evaluators=[ssm_prediction]",
        "evaluators.ssm.prediction.horizon=4",
        "evaluators.ssm.prediction.weightings=[heteroscedastic]",
    )
    metrics = json.loads((evaluate / "run" / "metrics.json").read_text())
    assert any(key.startswith("eval/ssm.prediction/") for key in metrics), sorted(metrics)

    # resuming for one more epoch re-measures last.ckpt with the weights it trained on to
    resumed_from = _lbar(last)
    cfg = _run(tmp_path, "evaluators=[]", "trainer.max_epochs=3", "ckpt=last")
    assert read_checkpoint(last)["epoch"] == 2
    assert _lbar(last) == pytest.approx(_lbar_by_hand(last, cfg), rel=1e-4)
    assert _lbar(last) != pytest.approx(resumed_from, rel=1e-4)
