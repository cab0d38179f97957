"""Every chapter-4 evaluator's figures, read on their matplotlib objects after a tiny real run:
labels with units, legends, integer ticks for steps, nothing outside the figure
(:func:`robossl.figures.check_figure`). One test per evaluator, so a failing one is named."""

from __future__ import annotations

import pytest

from robossl.testing import assert_readable_figures, plugin_evaluators, record_tiny_runs

#: tiny runs that between them select every evaluator of the plugin
TINY_RUNS = {
    "panda": [
        "experiment=ggik/quick",
        "evaluators=[ggik_accuracy,ggik_refinement,ggik_joint_limits,ggik_multimodality,ggik_timing,ggik_generalization]",
        "dataset.num_train=64",
        "dataset.num_val=16",
        "dataset.batch_size=16",
        "model.hidden=8",
        "model.num_layers=1",
        "trainer.max_epochs=1",
        "evaluators.ggik.accuracy.num_problems=4",
        "evaluators.ggik.accuracy.num_samples=4",
        "evaluators.ggik.accuracy.keep=4",
        "evaluators.ggik.refinement.num_problems=4",
        "evaluators.ggik.refinement.num_samples=4",
        "evaluators.ggik.refinement.keep=4",
        "evaluators.ggik.refinement.local_iters=5",
        "evaluators.ggik.joint_limits.num_problems=4",
        "evaluators.ggik.joint_limits.num_samples=4",
        "evaluators.ggik.joint_limits.keep=4",
        "evaluators.ggik.joint_limits.max_points=64",
        "evaluators.ggik.multimodality.num_problems=4",
        "evaluators.ggik.multimodality.num_samples=8",
        "evaluators.ggik.multimodality.scatter_samples=32",
        "evaluators.ggik.timing.samples=[1,4]",
        "evaluators.ggik.timing.dofs=[6,12]",
        "evaluators.ggik.timing.repeats=2",
        "evaluators.ggik.generalization.robots=[ur10]",
        "evaluators.ggik.generalization.num_problems=4",
        "evaluators.ggik.generalization.num_samples=4",
        "evaluators.ggik.generalization.keep=4",
    ],
}

EVALUATORS = plugin_evaluators("ggik")


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    return record_tiny_runs(tmp_path_factory.mktemp("figures"), TINY_RUNS)


@pytest.mark.slow
@pytest.mark.parametrize("evaluator", EVALUATORS)
def test_each_evaluator_saves_figures_a_reader_can_read(records, evaluator):
    assert_readable_figures(records, evaluator, TINY_RUNS)
