"""The evaluators' statistics and tables, checked against the dissertation's own arithmetic."""

from __future__ import annotations

import math

import pytest

from robossl.errors import ConfigError
from robossl.validation import check_kwargs
from robossl_pvp.collection import CollectionConfig
from robossl_pvp.cycle import INTERVENTIONS, CycleRecord
from robossl_pvp.evaluators.collection_ablation import (
    SETTINGS,
    CollectionAblation,
    ablation_row,
    bar_figure,
)
from robossl_pvp.stats import binomial_interval, paired_sign_test


def record(k, intervention=None, cause=None, sim_in_goal=True):
    outcome = "intervention" if intervention else ("kept" if cause is None else "discarded")
    return CycleRecord(k, outcome, cause, intervention, "", "blue plate", sim_in_goal, 0, 1.0)


@pytest.mark.parametrize(("failures", "per_intervention"), [(15, 9), (3, 43), (0, 128)])
def test_cycles_per_intervention_reproduces_section_5_4_1(failures, per_intervention):
    # "failed a total of 15 times ... an average of nine episodes collected before a human
    # intervention"; three failures: 43; none: all 128. 8 runs of 16 cycles.
    flat = [record(k, "object_out_of_place" if k < failures else None) for k in range(128)]
    runs = [flat[i : i + 16] for i in range(0, 128, 16)]
    row = ablation_row("pad_pairs", "naive", False, False, runs)
    assert round(row["cycles_per_intervention"]) == per_intervention
    assert row["interventions"] == failures and row["cycles"] == 128


def test_ablation_row_counts_kept_misplaced_and_interventions_and_the_figure_stacks_them():
    run = [
        record(0, "stuck_in_gripper", cause="dropped"),
        record(1, cause=None, sim_in_goal=False),  # kept, but the simulator says misplaced
        record(2, cause=None),
        record(3, cause="place_rejected", sim_in_goal=False),
        record(4, "object_lost", cause="dropped"),
    ]
    row = ablation_row("pad_pairs", "tr", False, True, [run])
    assert row["kept"] == 2 and row["kept_misplaced_by_sim"] == 1 and row["discarded"] == 1
    assert [row[i] for i in INTERVENTIONS] == [1, 1, 0, 0] and row["interventions"] == 2
    assert row["cause:dropped"] == 2 and row["cause:place_rejected"] == 1
    low, high = (float(x) for x in row["intervention_rate_95ci"].split("-"))
    assert low < 2 / 5 < high
    rows = [ablation_row("pad_pairs", name, ccg, tr, [run]) for name, ccg, tr in SETTINGS]
    axes = bar_figure(rows).axes[0]
    assert sum(p.get_height() for p in axes.patches) == 2 * len(SETTINGS)
    assert [s[1:] for s in SETTINGS] == [(False, False), (False, True), (True, False), (True, True)]


def test_paired_sign_test_and_binomial_interval():
    # 8 runs, the first setting fewer interventions in every run: p = 2 / 2^8
    test = paired_sign_test([0] * 8, [1] * 8)
    assert test["a_lower"] == 8 and test["ties"] == 0
    assert test["p_sign"] == pytest.approx(2 / 2**8)
    tied = paired_sign_test([1, 2], [1, 2])
    assert tied["ties"] == 2 and tied["p_sign"] == 1.0
    with pytest.raises(ValueError, match="different lengths"):
        paired_sign_test([1], [1, 2])
    low, high = binomial_interval(0, 128)
    assert low == 0.0 and 0.02 < high < 0.03  # the rule of three: ~3 / 128


def test_unknown_contact_or_planner_is_refused_with_the_names_there_are():
    with pytest.raises(ConfigError, match="pad_pairs") as err:
        CollectionAblation(contacts=["rubber"])
    assert "objects_own" in str(err.value) and "stiff_contact" in str(err.value)
    with pytest.raises(ConfigError, match="point_cloud"):
        CollectionAblation(planner="oracle")
    with pytest.raises(ConfigError, match="CollectionConfig.planner"):
        CollectionConfig(planner="oracle")


@pytest.mark.parametrize("key", ["grasp_noise_t", "grasp_noise_deg"])
def test_grasp_noise_must_be_finite_and_non_negative(key):
    where = "evaluators.collection"
    with pytest.raises(ConfigError, match=f"{where}.{key}"):
        check_kwargs(CollectionAblation, {key: -0.001}, where)
    assert check_kwargs(CollectionAblation, {key: 0.003}, where) == {key: 0.003}
    for bad in (-1.0, math.nan):
        with pytest.raises(ConfigError, match=f"CollectionConfig.{key}"):
            CollectionConfig(**{key: bad})
