"""Every mistake a user can make is caught before training, as one paragraph.

Group names and output folders are checked by the CLI before Hydra composes anything;
plugin arguments, top-level keys and the monitored metric by the runner, in process here.
"""

from __future__ import annotations

import logging

import pytest
from cli_runner import robossl

from robossl.errors import ConfigError, RunDiverged

QUICK = ["experiment=coretest/quick", "trainer.max_epochs=2", "dataset.num_samples=600"]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["experiment=coretest/quik"], "Did you mean `experiment=coretest/quick`"),
        (["experiment=coretest/quick", "model=coretst"], "Did you mean `model=coretest`"),
        (
            ["experiment=coretest/quick", "hparams_search=coretest_optna"],
            "Did you mean `hparams_search=coretest_optuna`",
        ),
        (["-m", "experiment=coretest/quick", "model=coretest,coretst"], "`model=coretst`"),
    ],
)
def test_misspelt_group_options_are_refused_with_close_names(plugin_site, tmp_path, args, expected):
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 2
    assert expected in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "outputs").exists()


def test_an_output_folder_that_cannot_be_made_is_refused(plugin_site, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for key in ("paths.output_root", "hydra.run.dir"):
        result = robossl([*QUICK, f"{key}={blocker}/runs"], tmp_path, plugin_site)
        assert result.returncode == 2
        assert f"`{key}={blocker}/runs`" in result.stderr and "is a file" in result.stderr


def test_a_bad_argument_on_the_command_line_is_one_paragraph(plugin_site, tmp_path):
    result = robossl([*QUICK, "dataset.batch_size=0"], tmp_path, plugin_site)
    assert result.returncode != 0
    assert "`dataset.batch_size=0` is invalid" in result.stderr
    assert "Traceback" not in result.stderr
    assert not list(tmp_path.rglob("metrics.json"))


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["dataset.batch_size=0"], "`dataset.batch_size=0` is invalid"),
        (["model.lr=nan"], "`model.lr=nan` is invalid"),
        (["model.hidden=abc"], "`model.hidden='abc'` is invalid"),
        (["+model.hiden=3"], "Did you mean `model.hidden`"),
        (["monitor_mode=mn"], "`monitor_mode='mn'` is invalid"),
        (["seed=1.5"], "`seed=1.5` is invalid"),
        (["threads=0"], "`threads=0` is invalid"),
        (["matmul_precision=tf32"], "`matmul_precision='tf32'` is invalid"),
        (["trainer.max_epochs=many"], "`trainer.max_epochs='many'` is invalid"),
        (["model.name=coretest.regresor"], "Did you mean 'coretest.regressor'"),
        (
            ["evaluators.coretest.mse.name=coretest.mes"],
            "set `evaluators.coretest.mse.name=coretest.mse`",
        ),
        (
            ["+evaluators.coretest.mse.max_pionts=5"],
            "Did you mean `evaluators.coretest.mse.max_points`",
        ),
        (["ckpt=/nonexistent/model.ckpt"], "no such checkpoint file"),
        (["init_weights=/nonexistent/w.ckpt"], "`init_weights=/nonexistent/w.ckpt`: no such"),
        (["init_weights=/nonexistent/w.ckpt", "fit=false"], "cannot be combined with `fit=false`"),
    ],
)
def test_bad_values_fail_before_training(run_in_process, tmp_path, args, expected):
    with pytest.raises(ConfigError) as err:
        run_in_process(*QUICK, *args)
    assert expected in str(err.value)
    assert not list(tmp_path.rglob("*.ckpt"))  # nothing was trained


def test_a_misspelt_monitor_fails_after_the_sanity_check(run_in_process, tmp_path):
    with pytest.raises(ConfigError) as err:
        run_in_process(*QUICK, "monitor=val/los")
    assert "Did you mean `monitor=val/loss`" in str(err.value)
    assert not list(tmp_path.rglob("*.ckpt"))  # before the first training step


def test_a_diverging_run_warns_and_stops_when_asked(run_in_process, caplog):
    with caplog.at_level(logging.WARNING):
        run_in_process(*QUICK, "model.lr=1e12", "trainer.max_epochs=1")
    assert "the run diverged" in caplog.text
    with pytest.raises(RunDiverged, match="the run diverged"):
        run_in_process(*QUICK, "model.lr=1e12", "on_nonfinite=stop")


def test_a_run_without_a_model_fails_before_any_data_is_made(run_in_process, tmp_path):
    with pytest.raises(ConfigError, match="training needs a `model`"):
        run_in_process("dataset=coretest")
    assert not (tmp_path / "cache").exists()


def test_a_checkpoint_of_other_options_names_the_keys_that_differ(tmp_path):
    import lightning as L
    from torch import nn

    from robossl.checkpoints import load_weights, write_checkpoint

    class TwoLayers(L.LightningModule):
        def __init__(self, layers: int):
            super().__init__()
            self.net = nn.Sequential(*(nn.Linear(2, 2) for _ in range(layers)))

    path = tmp_path / "other.ckpt"
    write_checkpoint({"state_dict": TwoLayers(1).state_dict()}, path)
    with pytest.raises(ConfigError) as info:
        load_weights(TwoLayers(2), path)
    message = str(info.value)
    assert "does not fit TwoLayers" in message and "\n" not in message
    assert "net.1.weight" in message and "net.1.bias" in message  # the missing keys, by name
