"""Every chapter-5 evaluator's figures, read on their matplotlib objects after a tiny real run:
labels with units, legends, integer ticks for steps, nothing outside the figure
(:func:`robossl.figures.check_figure`). One test per evaluator, so a failing one is named."""

from __future__ import annotations

import pytest

from robossl import registry
from robossl.figures import summarise_problems
from robossl.testing import record_figures

#: tiny runs that between them select every evaluator of the plugin
TINY_RUNS = {
    "dish_rack": [
        "experiment=pvp/quick",
        "dataset.num_demos=2",
        "dataset.num_workers=0",
        "trainer.max_epochs=1",
        "evaluators.placing.num_rollouts=1",
        "evaluators.placing.max_steps=4",
        "evaluators=[pvp_placing,pvp_collection,pvp_replay]",
        "evaluators.collection.num_runs=1",
        "evaluators.collection.cycles_per_run=1",
        "evaluators.replay.num_demos=2",
    ],
}

EVALUATORS = sorted(s.name for s in registry.list_plugins("evaluator") if s.name.startswith("pvp."))


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    root = tmp_path_factory.mktemp("figures")
    cache = f"paths.cache_dir={root / 'cache'}"
    found = []
    for name, overrides in TINY_RUNS.items():
        found += record_figures(str(root / name), *overrides, cache)
    return found


@pytest.mark.slow
@pytest.mark.parametrize("evaluator", EVALUATORS)
def test_each_evaluator_saves_figures_a_reader_can_read(records, evaluator):
    key = evaluator.split(".", 1)[1]
    mine = [r for r in records if r.evaluator == key]
    assert mine, f"{evaluator} saved no figure in the tiny runs {sorted(TINY_RUNS)}"
    problems = summarise_problems(mine)
    assert not problems, problems
