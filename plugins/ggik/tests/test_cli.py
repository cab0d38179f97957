"""``robossl ggik``: the command the distribution contributes through ``robossl.commands``."""

import json
from importlib.metadata import entry_points

import torch

from robossl_ggik import cli
from robossl_ggik.checkpoints import load_model, save_shipped
from robossl_ggik.model import GGIK


def test_the_command_is_an_entry_point_with_a_summary():
    (ep,) = [ep for ep in entry_points(group="robossl.commands") if ep.name == "ggik"]
    module = ep.load()
    assert module is cli and module.__doc__.splitlines()[0].strip()


def test_export_then_evaluate_a_checkpoint(tmp_path, capsys):
    torch.manual_seed(0)
    source = save_shipped(GGIK(hidden=8, num_layers=1), tmp_path / "run.ckpt")
    target = tmp_path / "shipped" / "tiny.ckpt"
    assert cli.main(["export", str(source), str(target)]) == 0
    assert load_model(target).hparams.hidden == 8
    capsys.readouterr()
    argv = ["evaluate", "panda", "--checkpoint", str(target), "--goals", "3", "--samples", "4"]
    assert cli.main([*argv, "--keep", "2"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["pos_mm_min"] <= stats["pos_mm_mean"] <= stats["pos_mm_max"]
    assert 0 <= stats["best_within_1mm_1deg"] <= 1 and "random_pos_mm_mean" in stats


def test_a_bad_argument_is_one_line_and_status_2(capsys):
    assert cli.main(["evaluate", "r2d2"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'r2d2'" in err and "Traceback" not in err
