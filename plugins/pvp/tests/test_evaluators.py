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


def test_paired_rows_test_interventions_run_by_run():
    from robossl_pvp.evaluators.collection_ablation import _paired_rows

    # 8 runs; the naive setting needs a person once in every run, CCG+TR never
    runs = {
        ("pad_pairs", name): [[record(0, "object_lost" if name == "naive" else None)]] * 8
        for name, _, _ in SETTINGS
    }
    rows = {(r["a"], r["b"]): r for r in _paired_rows("pad_pairs", runs)}
    assert len(rows) == 6
    row = rows[("naive", "ccg_tr")]
    assert row["b_lower"] == 8 and row["ties"] == 0 and row["p_sign"] == pytest.approx(2 / 2**8)
    assert rows[("tr", "ccg")]["ties"] == 8 and rows[("tr", "ccg")]["p_sign"] == 1.0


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
    where = "evaluators.pvp.collection"
    with pytest.raises(ConfigError, match=f"{where}.{key}"):
        check_kwargs(CollectionAblation, {key: -0.001}, where)
    assert check_kwargs(CollectionAblation, {key: 0.003}, where) == {key: 0.003}
    for bad in (-1.0, math.nan):
        with pytest.raises(ConfigError, match=f"CollectionConfig.{key}"):
            CollectionConfig(**{key: bad})
