"""The chapter-3 experiments compose as documented: section 3.8's settings in the pendulum
paper config, Fig. 3.5's 4 -> 20 horizon within the episodes, and the MIT pushing protocol of
Tables 3.2-3.3 (5 -> 37 in 48 frames, the 50-unit MLP probe, its sensor layout)."""

from __future__ import annotations

import pytest
import torch
from omegaconf import OmegaConf

from robossl.build import build
from robossl.testing import compose_config


def _model(cfg):
    return build("model", OmegaConf.to_container(cfg.model, resolve=True), "model", {})


def _weight_normed(module) -> bool:
    return hasattr(module, "parametrizations") and "weight" in module.parametrizations


def test_the_pendulum_paper_config_has_section_3_8_settings():
    cfg = compose_config("experiment=ssm/pendulum")
    assert cfg.dataset.batch_size == 32 and cfg.dataset.episode_length == 32
    m = cfg.model
    assert (m.hidden_size, m.weight_norm, m.rnn_grad_clip) == (256, True, 0.5)
    model = _model(cfg)
    assert model.dynamics.cell.hidden_size == 256 and _weight_normed(model.dynamics.weights)
    assert _weight_normed(model.encoder.head.mean) and not _weight_normed(model.dynamics.cell)


@pytest.mark.parametrize("name", ["pendulum", "quick"])
def test_pendulum_episodes_hold_fig_3_5s_horizon(name):
    cfg = compose_config(f"experiment=ssm/{name}")
    p = cfg.evaluators.ssm.prediction
    assert (p.num_condition, p.horizon) == (4, 20)
    assert p.num_condition + p.horizon <= cfg.dataset.episode_length
    assert cfg.evaluators.ssm.latent_map.horizon + 4 <= cfg.dataset.episode_length


def test_the_multimodal_configs_start_vague_and_weight_norm_the_mixing_layer():
    model = _model(compose_config("experiment=ssm/pushing"))
    assert model.hparams.initial_var == 20.0 and _weight_normed(model.dynamics.weights)


def test_the_mit_experiment_follows_tables_3_2_and_3_3():
    cfg = compose_config("experiment=ssm/mit_pushing", "dataset.root=/data/mit")
    d, e = cfg.dataset, cfg.evaluators.ssm
    assert d.name == "ssm.mit_pushing" and d.max_episodes == 2332 and d.episode_length == 48
    assert list(d.shapes) == ["ellip1", "ellip2", "ellip3"] and len(d.surfaces) == 4
    assert (e.prediction.num_condition, e.prediction.horizon) == (5, 37)
    assert (e.regression.num_condition, e.regression.horizon) == (5, 37)
    assert list(e.regression.probes) == ["mlp"] and list(e.regression.mlp_hidden) == [50]
    model = _model(cfg)
    batch = {
        "image": torch.zeros(1, 3, 1, 64, 64),
        "action": torch.zeros(1, 3, 2),
        "proprio": torch.zeros(1, 3, d.samples_per_frame, 2),
        "force_torque": torch.zeros(1, 3, d.samples_per_frame, 3),
    }
    with torch.no_grad():
        assert torch.isfinite(model.elbo(batch)["elbo"]).all()
