"""The evaluators' statistics and tables, checked against the dissertation's own arithmetic."""

from __future__ import annotations

import math

import pytest

from robossl.errors import ConfigError
from robossl.validation import check_kwargs
from robossl_pvp.collection import CAUSES, CollectionConfig
from robossl_pvp.evaluators.collection_ablation import (
    SETTINGS,
    CollectionAblation,
    ablation_row,
    bar_figure,
)


@pytest.mark.parametrize(("failures", "per_intervention"), [(15, 9), (3, 43), (0, 128)])
def test_episodes_per_intervention_reproduces_section_5_4_1(failures, per_intervention):
    # "failed a total of 15 times ... an average of nine episodes collected before a human
    # intervention"; three failures: 43; none: all 128.
    causes = ["misplaced"] * failures + [None] * (128 - failures)
    row = ablation_row("naive", False, False, causes)
    assert round(row["episodes_per_intervention"]) == per_intervention
    assert row["failures"] == failures and row["failures_per_episode"] == failures / 128


def test_ablation_row_counts_each_cause_and_the_figure_stacks_them():
    causes = ["dropped", "misplaced", "dropped", None, "unstable_grasp"]
    row = ablation_row("tr", False, True, causes)
    assert [row[c] for c in CAUSES] == [0, 0, 0, 1, 2, 1]
    assert row["failures"] == 4 and row["episodes"] == 5
    rows = [ablation_row(name, ccg, tr, causes) for name, ccg, tr in SETTINGS]
    axes = bar_figure(rows).axes[0]
    heights = sum(p.get_height() for p in axes.patches)
    assert heights == 4 * len(SETTINGS)
    assert [s[1:] for s in SETTINGS] == [(False, False), (False, True), (True, False), (True, True)]


@pytest.mark.parametrize("key", ["grasp_noise_t", "grasp_noise_deg"])
def test_grasp_noise_must_be_finite_and_non_negative(key):
    where = "evaluators.collection"
    with pytest.raises(ConfigError, match=f"{where}.{key}"):
        check_kwargs(CollectionAblation, {key: -0.001}, where)
    assert check_kwargs(CollectionAblation, {key: 0.003}, where) == {key: 0.003}
    for bad in (-1.0, math.nan):
        with pytest.raises(ConfigError, match=f"CollectionConfig.{key}"):
            CollectionConfig(**{key: bad})
