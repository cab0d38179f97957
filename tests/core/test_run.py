"""Whole runs through the real CLI: run dir contents, TensorBoard, checkpoints, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_runner import robossl
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

QUICK = ["experiment=coretest/quick", "trainer.max_epochs=2", "dataset.num_samples=600"]


def run_dir_of(output: str) -> Path:
    """The run dir a run printed ('Results in <dir> ...')."""
    for line in output.splitlines():
        if "Results in " in line:
            return Path(line.split("Results in ", 1)[1].split(" (", 1)[0])
    raise AssertionError(f"no run dir printed:\n{output}")


def events(run_dir: Path) -> EventAccumulator:
    acc = EventAccumulator(str(run_dir / "tensorboard"), size_guidance={"images": 0})
    acc.Reload()
    return acc


@pytest.fixture(scope="module")
def trained_output(plugin_site, tmp_path_factory) -> str:
    cwd = tmp_path_factory.mktemp("run")
    result = robossl(QUICK, cwd, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout + result.stderr


@pytest.fixture(scope="module")
def trained(trained_output) -> Path:
    return run_dir_of(trained_output)


def test_run_dir_holds_the_documented_files(trained):
    names = {p.name for p in trained.iterdir()}
    assert {".hydra", "metrics.json", "results.md", "tensorboard", "checkpoints"} <= names
    assert {"last.ckpt", "best.ckpt"} <= {p.name for p in (trained / "checkpoints").iterdir()}
    assert {"metrics.csv", "metrics.md", "prediction.png"} <= {
        p.name for p in (trained / "coretest.mse").iterdir()
    }


def test_metrics_json_is_flat_floats_with_eval_and_final_metrics(trained):
    metrics = json.loads((trained / "metrics.json").read_text())
    assert all(isinstance(v, float) for v in metrics.values())
    assert {"eval/coretest.mse/mse", "eval/coretest.mse/r2", "val/loss", "train/loss"} <= set(
        metrics
    )
    assert metrics["eval/coretest.mse/mse"] < 1.0  # learnt something: target variance ~1
    assert "robossl experiment=coretest/quick" in (trained / "results.md").read_text()


def test_tensorboard_has_curves_one_table_per_evaluator_figures_and_hparams(trained):
    acc = events(trained)
    tags = acc.Tags()
    metrics = json.loads((trained / "metrics.json").read_text())
    # training curves and the evaluator's headline metrics (comparable across a sweep's runs);
    # Lightning's epoch counter is no chart; every metric is in the evaluator's text table
    assert {"train/loss", "val/loss", "eval/coretest.mse/mse", "eval/coretest.mse/r2"} <= set(
        tags["scalars"]
    )
    assert "epoch" not in tags["scalars"]
    (table,) = acc.Tensors("eval/coretest.mse/text_summary")
    text = table.tensor_proto.string_val[0].decode()
    assert "| r2 |" in text and "| mse |" in text
    assert "eval/coretest.mse/prediction" in tags["images"]
    assert acc.Scalars("eval/coretest.mse/mse")[0].value == pytest.approx(
        metrics["eval/coretest.mse/mse"], rel=1e-5
    )
    from tensorboard.plugins.hparams import plugin_data_pb2

    # a session without an experiment summary: TensorBoard builds the columns from every run
    # in the folder (one chapter's would otherwise be imposed on all), differing keys first
    content = acc.PluginTagToContent("hparams")
    assert "_hparams_/experiment" not in content
    start = plugin_data_pb2.HParamsPluginData.FromString(
        content["_hparams_/session_start_info"]
    ).session_start_info
    # the command line's keys, not every default or null of the config
    assert set(start.hparams) == {"experiment", "trainer/max_epochs", "dataset/num_samples", "seed"}
    assert start.hparams["experiment"].string_value == "coretest/quick"


def test_the_run_ends_with_what_it_found(trained_output):
    assert "What the run found:" in trained_output
    assert "coretest.mse: Test-set error of the regressor" in trained_output
    assert "mean squared error on the test split" in trained_output
    results = (run_dir_of(trained_output) / "results.md").read_text()
    assert "## coretest.mse" in results and "| headline metric | value | meaning |" in results
    assert "## Training" in results


def test_evaluating_a_checkpoint_without_training(trained, plugin_site, tmp_path):
    ckpt = trained / "checkpoints" / "best.ckpt"
    result = robossl([*QUICK, f"ckpt={ckpt}"], tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    again = json.loads((run_dir_of(result.stdout + result.stderr) / "metrics.json").read_text())
    first = json.loads((trained / "metrics.json").read_text())
    assert again["eval/coretest.mse/mse"] == pytest.approx(first["eval/coretest.mse/mse"])
    assert "train/loss" not in again


def test_init_weights_starts_training_from_a_checkpoint(trained, plugin_site, tmp_path):
    # with a zero learning rate the fine-tuned model keeps the loaded weights exactly
    ckpt = trained / "checkpoints" / "best.ckpt"
    args = [*QUICK, f"init_weights={ckpt}", "model.lr=0", "trainer.max_epochs=1"]
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    output = result.stdout + result.stderr
    assert "Training starts from the weights of" in output
    again = json.loads((run_dir_of(output) / "metrics.json").read_text())
    first = json.loads((trained / "metrics.json").read_text())
    assert again["eval/coretest.mse/mse"] == pytest.approx(first["eval/coretest.mse/mse"])
    assert "train/loss" in again


def test_fit_false_runs_evaluators_only(trained, plugin_site, tmp_path):
    ckpt = trained / "checkpoints" / "last.ckpt"
    result = robossl([*QUICK, "fit=false", f"ckpt={ckpt}"], tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = run_dir_of(result.stdout + result.stderr)
    assert not (run_dir / "checkpoints").exists()
    assert "eval/coretest.mse/mse" in json.loads((run_dir / "metrics.json").read_text())


def test_failing_evaluator_keeps_the_metrics_of_the_others(plugin_site, bad_site, tmp_path):
    args = [
        *QUICK,
        "model.name=robossl-coretest:coretest.regressor",
        "+evaluators.bad.raises.name=bad.raises",
    ]
    result = robossl(args, tmp_path, plugin_site, bad_site)
    assert result.returncode != 0
    assert "evaluator exploded on purpose" in result.stderr and "Traceback" not in result.stderr
    (metrics_file,) = tmp_path.rglob("metrics.json")
    metrics = json.loads(metrics_file.read_text())
    assert "eval/coretest.mse/mse" in metrics
    assert not any(k.startswith("eval/bad.raises/") for k in metrics)
    assert "ValueError" in (metrics_file.parent / "bad.raises" / "error.txt").read_text()


def test_model_raising_in_init_names_the_plugin(plugin_site, bad_site, tmp_path):
    result = robossl([*QUICK, "model.name=bad.init"], tmp_path, plugin_site, bad_site)
    assert result.returncode != 0
    assert "model 'bad.init'" in result.stderr and "robossl-badplugins" in result.stderr
    assert "model refuses to be built" in result.stderr


@pytest.mark.slow
def test_evaluator_options_without_a_selection_are_not_run(plugin_site, tmp_path):
    # `ggik.accuracy` is an evaluator file's key, so tuning it unselected is legitimate
    args = [*QUICK, "+evaluators.ggik.accuracy.num_problems=5"]
    result = robossl(args, tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "evaluators.ggik.accuracy sets options but is not selected" in result.stdout
    assert "add ggik_accuracy to `evaluators=[...]`" in result.stdout
    (metrics_file,) = tmp_path.rglob("metrics.json")
    metrics = json.loads(metrics_file.read_text())
    assert "eval/coretest.mse/mse" in metrics
    assert not any(k.startswith("eval/ggik.accuracy/") for k in metrics)


@pytest.mark.parametrize(
    ("override", "said"),
    [
        # a key other than its entry-point name: one name per evaluator
        (
            "+evaluators.coretest.mine.name=coretest.mse",
            "move its options to `evaluators.coretest.mse`",
        ),
        # the flat layout of before: the node is one level too high
        ("+evaluators.mine.name=coretest.mse", "options belong under `evaluators.coretest.mse`"),
    ],
)
def test_an_evaluator_is_keyed_by_its_entry_point_name(plugin_site, tmp_path, override, said):
    result = robossl([*QUICK, override], tmp_path, plugin_site)
    assert result.returncode != 0
    assert said in result.stderr and "Traceback" not in result.stderr
    assert not list(tmp_path.rglob("metrics.json"))
