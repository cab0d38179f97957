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
    names = sorted(p.name for p in out.parent.iterdir())
    assert names == ["dino.pt", "dino.pt.sha256"]  # its checksum, no temporary left behind
    training = torch.load(out, weights_only=True)["training"]
    assert training["command"].startswith("robossl photobot train-dino --out")
    assert 0 < training["teacher_usage_last"] <= 256


def test_renders_are_kept_and_reused(tmp_path, capsys):
    renders = tmp_path / "renders"
    argv = ["train-dino", "--images", "3", "--steps", "1", "--size", "48", "--width", "64"]
    argv += ["--batch-size", "2", "--renders", str(renders)]
    assert cli.main([*argv, "--out", str(tmp_path / "a.pt")]) == 0
    made = sorted(p.stat().st_mtime_ns for p in renders.glob("*.png"))
    assert len(made) == 3
    assert cli.main([*argv, "--out", str(tmp_path / "b.pt")]) == 0  # reads, does not re-render
    assert sorted(p.stat().st_mtime_ns for p in renders.glob("*.png")) == made
    assert "3 renders of 48 x 64 px" in capsys.readouterr().out
    assert cli.main([*argv[:2], "4", *argv[3:], "--out", str(tmp_path / "c.pt")]) == 2
    assert "holds 3 renders of 48 x 64 px, not 4" in capsys.readouterr().err


def test_a_bad_argument_is_one_line_and_status_2(tmp_path, capsys):
    assert cli.main(["train-dino", "--out", str(tmp_path), "--images", "4"]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and "Traceback" not in err
    assert cli.main(["train-dino", "--out", str(tmp_path / "x.pt"), "--steps", "0"]) == 2
    assert "--steps must be at least 1" in capsys.readouterr().err
