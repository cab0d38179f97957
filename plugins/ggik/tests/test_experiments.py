"""The GGIK experiments compose as documented: the paper experiments at the authors'
architecture with section 4.3.3's node types, the shipped-model experiment as it was trained."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from robossl.build import build
from robossl.testing import compose_config
from robossl_ggik.checkpoints import read_shipped
from robossl_ggik.model import saved_architecture

PAPER = ("panda", "multi_robot", "joint_limits", "generalization", "ablation")


def _model(cfg):
    return build("model", OmegaConf.to_container(cfg.model, resolve=True), "model", {})


@pytest.mark.parametrize("name", PAPER)
def test_paper_experiments_use_the_authors_architecture(name):
    m = compose_config(f"experiment=ggik/{name}").model
    assert (m.hidden, m.mlp_hidden, m.num_layers) == (64, 128, 5)
    assert m.node_types == "dissertation" and m.latent_dim == 16 and m.num_components == 16
    if name in ("panda", "multi_robot"):  # the decoder-output ablation's choice
        assert m.output == "egnn" and m.coord_gain == 1e-3 and m.beta == 1.0


def test_the_paper_panda_model_builds_at_the_authors_widths():
    model = _model(compose_config("experiment=ggik/panda"))
    layer = model.decoder.layers[0]
    assert layer.edge_rest[2].out_features == 64 and layer.phi_h[0].out_features == 128
    assert model.hparams.node_types == "dissertation"


@pytest.mark.parametrize(
    ("experiment", "name", "node_types"),
    [("shipped", "panda", "dissertation"), ("shipped_multi_robot", "multi_robot", "dissertation")],
)
def test_the_shipped_experiments_keep_what_the_shipped_models_were_trained_with(
    experiment, name, node_types
):
    model = _model(compose_config(f"experiment=ggik/{experiment}"))  # a mismatch: ConfigError
    assert saved_architecture(model.hparams) == saved_architecture(read_shipped(name)[0])
    assert model.hparams.node_types == node_types and model.output_head is None


def test_the_decoder_output_ablation_trains_the_settled_objective():
    cfg = compose_config("experiment=ggik/decoder_output", "model.output=anchors")
    m = cfg.model
    assert m.beta == 1.0 and m.beta_start == 1e-3 and m.beta_warmup_steps > 0
    assert m.node_types == "dissertation" and m.output == "anchors"
    assert cfg.monitor == "val/prior_point_err" and cfg.trainer.accelerator == "cpu"


def test_the_cpu_panda_run_is_the_paper_panda_model_on_a_time_budget():
    paper, cpu = (
        compose_config("experiment=ggik/panda").model,
        compose_config("experiment=ggik/panda_cpu"),
    )
    for key in ("hidden", "mlp_hidden", "num_layers", "node_types", "output", "beta"):
        assert cpu.model[key] == paper[key], key
    assert cpu.model.beta_start == 1e-3 and cpu.model.beta_warmup_steps > 0
    assert cpu.monitor == "val/prior_point_err" and cpu.trainer.accelerator == "cpu"
    assert cpu.trainer.max_time == "00:02:00:00"


def test_the_cpu_five_robot_run_is_the_paper_model_from_the_shipped_panda_weights():
    paper, cpu = (
        compose_config("experiment=ggik/multi_robot"),
        compose_config("experiment=ggik/multi_robot_cpu"),
    )
    for key in ("hidden", "mlp_hidden", "num_layers", "node_types", "output", "beta"):
        assert cpu.model[key] == paper.model[key], key
    assert list(cpu.dataset.robots) == list(paper.dataset.robots)
    # the Panda weights are past their KL warm-up: beta = 1 from the first step
    assert cpu.model.pretrained == "panda" and cpu.model.beta_warmup_steps == 0
    assert cpu.monitor == "val/prior_point_err" and cpu.trainer.max_time == "00:02:00:00"
    _model(cpu)  # the shipped Panda weights fit this network (a mismatch: ConfigError)


def test_the_cpu_panda_run_takes_the_authors_layout_as_one_override():
    # The command of Table 4.1 with both layouts (docs/benchmarks/authors.md).
    cfg = compose_config("experiment=ggik/panda_cpu", "model.layout=authors")
    model = _model(cfg)
    assert model.hparams.layout == "authors" and model.hparams.node_types == "dissertation"
    assert sum(p.numel() for p in model.parameters()) == 1_366_242
    assert compose_config("experiment=ggik/panda_cpu").model.layout == "ours"


def test_only_the_shipped_models_runs_decide_the_table_claims():
    """A quick run writes the same accuracy keys as the shipped model's, but its small
    model is not the one the claims are about: its summary must not decide them."""
    from robossl.claims.table import decided_by_run

    metrics = {
        "eval/ggik.accuracy/pos_err_mm_mean": 300.0,
        "eval/ggik.accuracy/ur10/pos_err_mm_mean": 300.0,
    }

    def decided(experiment: str) -> set[str]:
        cfg = OmegaConf.to_container(compose_config(f"experiment={experiment}"), resolve=False)
        return {name for name, _ in decided_by_run(metrics, cfg)}

    assert "ggik.table4_1_panda_accuracy" not in decided("ggik/quick")
    assert "ggik.table4_1_panda_accuracy" in decided("ggik/shipped")
    assert "ggik.table4_2_one_model_five_robots" in decided("ggik/shipped_multi_robot")
    assert "ggik.table4_2_one_model_five_robots" not in decided("ggik/shipped")
