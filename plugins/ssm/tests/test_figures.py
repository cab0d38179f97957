"""Every chapter-3 evaluator's figures, read on their matplotlib objects after a tiny real run:
labels with units, legends, integer ticks for steps, nothing outside the figure
(:func:`robossl.figures.check_figure`). One test per evaluator, so a failing one is named."""

from __future__ import annotations

import pytest

from robossl.testing import assert_readable_figures, plugin_evaluators, record_tiny_runs

#: tiny runs that between them select every evaluator of the plugin
TINY_RUNS = {
    "pendulum": [
        "experiment=ssm/quick",
        "evaluators=[ssm_prediction,ssm_latent_map,ssm_mpc]",
        "dataset.num_episodes=12",
        "dataset.episode_length=12",
        "model.hidden_size=16",
        "trainer.max_epochs=1",
        "evaluators.ssm.prediction.horizon=8",
        "evaluators.ssm.latent_map.horizon=8",
        "evaluators.ssm.mpc.steps=6",
        "evaluators.ssm.mpc.horizon=3",
        "evaluators.ssm.mpc.trials=1",
        "evaluators.ssm.mpc.settings=[[1,2]]",
        "evaluators.ssm.mpc.alternate=[2,2]",
        "evaluators.ssm.mpc.max_iters=2",
    ],
    "pushing": [
        "experiment=ssm/pushing",
        "dataset.num_episodes=16",
        "dataset.batch_size=8",
        "model.dim_z=4",
        "trainer.max_epochs=1",
        "evaluators.ssm.regression.max_train_batches=2",
    ],
}

EVALUATORS = plugin_evaluators("ssm")


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    return record_tiny_runs(tmp_path_factory.mktemp("figures"), TINY_RUNS)


@pytest.mark.slow
@pytest.mark.parametrize("evaluator", EVALUATORS)
def test_each_evaluator_saves_figures_a_reader_can_read(records, evaluator):
    assert_readable_figures(records, evaluator, TINY_RUNS)
