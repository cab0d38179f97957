"""Every chapter-6 evaluator's figures, read on their matplotlib objects after a tiny real run:
labels with units, legends, integer ticks for steps, nothing outside the figure
(:func:`robossl.figures.check_figure`). One test per evaluator, so a failing one is named."""

from __future__ import annotations

import pytest

from robossl.testing import assert_readable_figures, plugin_evaluators, record_tiny_runs

#: tiny runs that between them select every evaluator of the plugin
TINY_RUNS = {
    "studio": [
        "experiment=photobot/quick",
        "evaluators=[photobot_suggestion,photobot_ransac,photobot_keypoints,photobot_view_match,photobot_correspondences,photobot_reference_styles]",
        "evaluators.photobot.suggestion.num_images=4",
        "evaluators.photobot.suggestion.num_queries=4",
        "evaluators.photobot.suggestion.image_size=32",
        "evaluators.photobot.ransac.study.num_pairs=1",
        "evaluators.photobot.ransac.steps=2",
        "evaluators.photobot.keypoints.study.num_pairs=1",
        "evaluators.photobot.keypoints.steps=2",
        "evaluators.photobot.keypoints.ks=[10,30]",
        "evaluators.photobot.view_match.study.num_pairs=1",
        "evaluators.photobot.view_match.steps=2",
        "evaluators.photobot.correspondences.num_pairs=1",
        "evaluators.photobot.correspondences.matchers=[oracle,sift]",
        "evaluators.photobot.reference_styles.study.num_pairs=1",
        "evaluators.photobot.reference_styles.steps=2",
        "evaluators.photobot.reference_styles.styles=[none,hue]",
        "evaluators.photobot.reference_styles.matchers=[sift]",
    ],
}

EVALUATORS = plugin_evaluators("photobot")


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    return record_tiny_runs(tmp_path_factory.mktemp("figures"), TINY_RUNS)


@pytest.mark.slow
@pytest.mark.parametrize("evaluator", EVALUATORS)
def test_each_evaluator_saves_figures_a_reader_can_read(records, evaluator):
    assert_readable_figures(records, evaluator, TINY_RUNS)
