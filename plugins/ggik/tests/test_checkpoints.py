"""Checkpoints: the shipped models are package data, the shipped format round-trips, and a
model can start from shipped weights (what ``experiment=ggik/shipped`` relies on)."""

import pytest
import torch

from robossl.errors import ConfigError
from robossl_ggik.checkpoints import (
    SHIPPED,
    load_model,
    read_shipped,
    save_shipped,
    shipped_checkpoint,
    shipped_path,
)
from robossl_ggik.model import GGIK, saved_architecture


def test_shipped_checkpoints_are_package_resources():
    import importlib.resources

    package = importlib.resources.files("robossl_ggik")
    for name in SHIPPED:
        path = shipped_path(name)
        assert path.is_file() and path.parent.name == "weights"
        assert path.read_bytes() == (package / "weights" / f"{name}.ckpt").read_bytes()
    assert shipped_checkpoint("panda") == shipped_path("panda")
    assert shipped_checkpoint("kuka") == shipped_path("multi_robot")  # no kuka model of its own
    with pytest.raises(ConfigError, match="shipped ones"):
        shipped_path("r2d2")


def test_shipped_format_is_weights_only_and_roundtrips(tmp_path):
    torch.manual_seed(0)
    model = GGIK(hidden=16, num_layers=2)
    path = save_shipped(model, tmp_path / "tiny.ckpt")
    assert set(torch.load(path, weights_only=True)) == {"hyper_parameters", "state_dict"}
    loaded = load_model(path)
    assert loaded.hparams.hidden == 16 and not loaded.training
    for key, value in model.state_dict().items():
        torch.testing.assert_close(loaded.state_dict()[key], value)
    with pytest.raises(ConfigError, match="does not exist"):
        load_model(tmp_path / "missing.ckpt")


@pytest.mark.parametrize("name", ["panda", "multi_robot"])
def test_pretrained_model_holds_the_shipped_weights(name):
    hparams, state = read_shipped(name)
    size = saved_architecture(hparams)
    model = GGIK(**size, pretrained=name)
    for key, value in state.items():
        torch.testing.assert_close(model.state_dict()[key], value)
    assert "pretrained" not in model.hparams  # a checkpoint of it holds its own weights
    with pytest.raises(ConfigError, match="model.hidden=64"):
        GGIK(**{**size, "hidden": 32}, pretrained=name)
