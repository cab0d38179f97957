"""Every chapter-5 evaluator's figures, read on their matplotlib objects after a tiny real run:
labels with units, legends, integer ticks for steps, nothing outside the figure
(:func:`robossl.figures.check_figure`). One test per evaluator, so a failing one is named."""

from __future__ import annotations

import pytest

from robossl.testing import assert_readable_figures, plugin_evaluators, record_tiny_runs

#: tiny runs that between them select every evaluator of the plugin
TINY_RUNS = {
    "dish_rack": [
        "experiment=pvp/quick",
        "dataset.num_demos=2",
        "dataset.num_workers=0",
        "trainer.max_epochs=1",
        "evaluators.pvp.placing.num_rollouts=1",
        "evaluators.pvp.placing.max_steps=4",
        "evaluators=[pvp_placing,pvp_collection,pvp_replay]",
        "evaluators.pvp.collection.num_runs=1",
        "evaluators.pvp.collection.cycles_per_run=1",
        "evaluators.pvp.replay.num_demos=2",
    ],
}

EVALUATORS = plugin_evaluators("pvp")


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    return record_tiny_runs(tmp_path_factory.mktemp("figures"), TINY_RUNS)


@pytest.mark.slow
@pytest.mark.parametrize("evaluator", EVALUATORS)
def test_each_evaluator_saves_figures_a_reader_can_read(records, evaluator):
    assert_readable_figures(records, evaluator, TINY_RUNS)
