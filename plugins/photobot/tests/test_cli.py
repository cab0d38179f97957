"""``robossl photobot train-dino``: the command the distribution contributes."""

from importlib.metadata import entry_points

import torch

from robossl_photobot import cli
from robossl_photobot.correspondences import DinoMatcher
from robossl_photobot.vit import load_checkpoint


def test_the_command_is_an_entry_point_with_a_summary():
    (ep,) = [ep for ep in entry_points(group="robossl.commands") if ep.name == "photobot"]
    module = ep.load()
    assert module is cli and module.__doc__.splitlines()[0].strip()


def test_train_dino_writes_a_loadable_checkpoint(tmp_path, capsys):
    out = tmp_path / "weights" / "dino.pt"
    argv = ["train-dino", "--out", str(out), "--images", "4", "--steps", "2", "--size", "64"]
    assert cli.main([*argv, "--seed", "0", "--batch-size", "2"]) == 0
    assert '"steps": 2' in capsys.readouterr().out
    model = load_checkpoint(out)
    assert model.config.embed_dim == 96 and all(torch.isfinite(p).all() for p in model.parameters())
    assert DinoMatcher.from_checkpoint(out).model.config == model.config
    assert [p.name for p in out.parent.iterdir()] == ["dino.pt"]  # no temporary left behind


def test_a_bad_argument_is_one_line_and_status_2(tmp_path, capsys):
    assert cli.main(["train-dino", "--out", str(tmp_path), "--images", "4"]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and "Traceback" not in err
    assert cli.main(["train-dino", "--out", str(tmp_path / "x.pt"), "--steps", "0"]) == 2
    assert "--steps must be at least 1" in capsys.readouterr().err
