"""``pvp.collection``: the CCG x TR ablation of uninterrupted collection, Fig 5.7 (section 5.4.1).

Each setting (neither compliant control for grasping (CCG) nor tactile regrasping (TR), each
alone, both) runs ``num_runs`` uninterrupted runs of ``cycles_per_run`` cycles
(:func:`robossl_pvp.cycle.run_cycles`: one reset, then pick, place back, look, again), under
each of the pad contact settings in ``contacts`` (:data:`CONTACTS`; none is preferred: Fig
5.7 is reported for each). Run ``r`` of every setting starts from the same scene and draws
the same per-cycle randomness, so the settings are compared paired by run. An intervention
is what a person had to fix (:data:`robossl_pvp.cycle.INTERVENTIONS`), decided on the
robot's own signals; the dissertation's "episodes collected per intervention" is
``cycles / interventions`` (128 / 15 ~ 9, 128 / 3 ~ 43, and all 128 without one). The
simulator scores beside it: how many demos the robot kept were misplaced.

The runs go through the core's worker pool (:func:`robossl.sim.map_episodes`), one run per
item; ``num_workers`` 0 runs them here.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence

from matplotlib.figure import Figure

from robossl import figures
from robossl.errors import ConfigError
from robossl.evaluation import (
    EvalContext,
    Needs,
    RunParts,
    rng,
    save_figure,
    track,
    write_table,
)
from robossl.sim import episode_seed, map_episodes
from robossl.stats import binomial_interval, sign_test
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveInt
from robossl_pvp.collection import CAUSES, PLANNERS, CollectionConfig, Collector
from robossl_pvp.cycle import INTERVENTIONS, CycleRecord, run_cycles
from robossl_pvp.evaluators.placing import check_scene_target
from robossl_pvp.tasks import PadContact

__all__ = ["CONTACTS", "SETTINGS", "CollectionAblation", "ablation_row"]

#: (name, ccg, tactile regrasp), in the order of Fig 5.7.
SETTINGS = (
    ("naive", False, False),
    ("tr", False, True),
    ("ccg", True, False),
    ("ccg_tr", True, True),
)

#: Pad/object contact settings Fig 5.7 is measured under (``PadContact``, tasks/contact.py).
CONTACTS = {
    "pad_pairs": PadContact(),  # torsional 0.05: the task's default
    "objects_own": PadContact(torsional=0.005),  # the objects' own torsional friction
    "stiff_contact": PadContact(
        solimp=(0.99, 0.999, 0.001, 0.5, 2.0), solreffriction=(0.004, 1.0)
    ),  # stiffer impedance and friction rows: less slide, less stiff-grasp preload
}


def cycles_per_intervention(cycles: int, interventions: int) -> float:
    """Cycles run per person's intervention: all of them when none was needed."""
    return cycles / max(interventions, 1)


def ablation_row(contact: str, name: str, ccg: bool, tr: bool, runs: list[list[CycleRecord]]):
    """One table row of a setting from its runs' cycle records."""
    records = [r for run in runs for r in run]
    kept = [r for r in records if r.outcome == "kept"]
    interventions = [r.intervention for r in records if r.intervention]
    row = {
        "contact": contact,
        "setting": name,
        "ccg": ccg,
        "tr": tr,
        "cycles": len(records),
        "interventions": len(interventions),
        "cycles_per_intervention": cycles_per_intervention(len(records), len(interventions)),
        "intervention_rate_95ci": "{:.2f}-{:.2f}".format(
            *binomial_interval(len(interventions), len(records))
        ),
        "kept": len(kept),
        "kept_misplaced_by_sim": sum(r.sim_in_goal is False for r in kept),
        "discarded": sum(r.outcome == "discarded" for r in records),
    }
    row.update({i: interventions.count(i) for i in INTERVENTIONS})
    row.update({f"cause:{c}": sum(r.cause == c for r in records) for c in CAUSES})
    return row


def _run(state: tuple, item: tuple) -> tuple:
    """One uninterrupted run (a worker's item): ``(contact, setting, run) -> records``."""
    env, base_config, cycles = state
    contact, (name, ccg, tr), run, seed = item
    env.task.pad_contact = CONTACTS[contact]  # read at the next compile: the run's reset
    config = CollectionConfig(**{**base_config, "ccg": ccg, "tactile_regrasp": tr})
    return contact, name, run, run_cycles(Collector(env, config), seed, cycles)


def _init(env, base_config: dict, cycles: int) -> tuple:
    return env, base_config, cycles


def bar_figure(rows: list[dict]) -> Figure:
    """Interventions per setting stacked by kind, cycles per intervention above each bar, one
    panel per contact setting."""
    contacts = list(dict.fromkeys(row["contact"] for row in rows))
    fig, axes = figures.new_figure(1, len(contacts), panel=(5.0, 3.4))
    colours = dict(zip(INTERVENTIONS, figures.colors(len(INTERVENTIONS)), strict=True))
    for ax, contact in zip(axes[0], contacts, strict=True):
        mine = [row for row in rows if row["contact"] == contact]
        names = [row["setting"] for row in mine]
        bottom = [0] * len(mine)
        for kind in INTERVENTIONS:
            counts = [row[kind] for row in mine]
            if any(counts):
                ax.bar(range(len(mine)), counts, bottom=bottom, label=kind, color=colours[kind])
                bottom = [b + c for b, c in zip(bottom, counts, strict=True)]
        top = max(1, *bottom)
        for i, row in enumerate(mine):
            per = row["cycles_per_intervention"]
            note = "none" if not row["interventions"] else f"{per:.3g} cycles / int."
            ax.text(i, bottom[i] + 0.02 * top, note, ha="center", va="bottom", fontsize=7)
        ax.set_xticks(range(len(mine)), names)
        ax.set_xlim(-0.6, len(mine) - 0.4)
        ax.set_ylim(0, 1.3 * top)
        ax.set_ylabel(f"interventions in {mine[0]['cycles']} cycles")
        ax.set_xlabel("setting (CCG: compliant grasp, TR: tactile regrasp)")
        figures.integer_axis(ax, "y")
        figures.fit_title(ax, f"contact: {contact}")
        figures.legend(ax, fontsize=7)
    fig.suptitle("Uninterrupted collection, CCG x TR (Fig 5.7)", fontsize=9)
    return fig


class CollectionAblation:
    """Interventions and cycles per intervention of uninterrupted PvP collection.

    Args:
        num_runs: uninterrupted runs per setting and contact (paired across settings).
        cycles_per_run: cycles in each run (one reset per run).
        target: the grasp planner's language target.
        planner: ``"point_cloud"`` (sensed, the default) or ``"mesh"`` (the simulator's exact
            meshes: an oracle of the scene).
        contacts: names of :data:`CONTACTS` to measure under, each reported.
        grasp_noise_t, grasp_noise_deg: injected perception error of the planned grasp
            poses (std per axis, metres and degrees; ``CollectionConfig``); 0 by default,
            since the sensed grasps carry their own errors.
        num_workers: worker processes for the runs (0: in this process).
    """

    needs = Needs(simulator=True)
    caption = (
        "Interventions of uninterrupted PvP collection in the four CCG x tactile-regrasp "
        "settings, paired by run (same scenes and draws), per pad contact (Fig. 5.7)."
    )
    headline = {
        "pad_pairs/*/interventions": "cycles of that setting that needed a person (pad pairs)",
        "*/*/interventions": "cycles of that contact and setting that needed a person",
    }

    def __init__(
        self,
        num_runs: PositiveInt = 8,
        cycles_per_run: PositiveInt = 16,
        target: str = "plates",
        planner: str = "point_cloud",
        contacts: Sequence[str] = ("pad_pairs",),
        grasp_noise_t: NonNegativeFloat = 0.0,
        grasp_noise_deg: NonNegativeFloat = 0.0,
        num_workers: NonNegativeInt = 2,
    ):
        unknown = [c for c in contacts if c not in CONTACTS]
        if unknown or not contacts:
            raise ConfigError(
                f"evaluators.pvp.collection.contacts={list(contacts)}: name one or more of "
                f"{list(CONTACTS)} (pad/object contact settings, robossl_pvp.evaluators."
                "collection_ablation.CONTACTS)"
            )
        if planner not in PLANNERS:
            raise ConfigError(f"evaluators.pvp.collection.planner={planner!r}: one of {PLANNERS}")
        self.num_runs, self.cycles_per_run = num_runs, cycles_per_run
        self.contacts, self.num_workers, self.target = list(contacts), num_workers, target
        self.base_config = {
            "target": target,
            "planner": planner,
            "grasp_noise_t": grasp_noise_t,
            "grasp_noise_deg": grasp_noise_deg,
        }

    def check_run(self, parts: RunParts) -> None:
        """The target must be one the run's scene can hold (checked before training)."""
        check_scene_target(parts.simulator, self.target)

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        """Write ``collection.csv/.md``, ``collection_cycles.csv``, ``collection_paired.csv``
        and ``collection.png``; return per-contact, per-setting metrics."""
        base = int(rng(ctx).integers(2**31))
        seeds = [episode_seed(base, r) for r in range(self.num_runs)]
        items = [
            (contact, setting, r, seeds[r])
            for contact, setting, r in itertools.product(
                self.contacts, SETTINGS, range(self.num_runs)
            )
        ]
        init = functools.partial(_init, base_config=self.base_config, cycles=self.cycles_per_run)
        runs: dict[tuple[str, str], list[list[CycleRecord]]] = {}
        cycle_rows = []
        done = map_episodes(ctx.simulator, init, _run, items, self.num_workers)
        for contact, name, r, records in track(ctx, done, "runs", total=len(items)):
            runs.setdefault((contact, name), []).append(records)
            cycle_rows += [
                {"contact": contact, "setting": name, "run": r, **c.row()} for c in records
            ]
        rows, metrics, paired = [], {}, []
        for contact in self.contacts:
            for name, ccg, tr in SETTINGS:
                row = ablation_row(contact, name, ccg, tr, runs[(contact, name)])
                rows.append(row)
                for key in (
                    "cycles",
                    "interventions",
                    "cycles_per_intervention",
                    "kept",
                    "kept_misplaced_by_sim",
                ):
                    metrics[f"{contact}/{name}/{key}"] = row[key]
            paired += _paired_rows(contact, runs)
        title = (
            f"PvP uninterrupted collection: {self.num_runs} runs x {self.cycles_per_run} cycles "
            "per setting and contact (same scene seeds); interventions by kind, cycles per "
            "intervention, demos kept and, by the simulator, kept but misplaced (Fig 5.7)."
        )
        write_table(rows, ctx.output_dir, "collection", title=title, float_format=".3g")
        write_table(cycle_rows, ctx.output_dir, "collection_cycles", float_format=".3g")
        write_table(
            paired,
            ctx.output_dir,
            "collection_paired",
            title="Interventions per run, paired by run across settings: exact sign test.",
            float_format=".3g",
        )
        save_figure(ctx, bar_figure(rows), "collection")
        return metrics


def _paired_rows(contact: str, runs: dict) -> list[dict]:
    """Each pair of settings: interventions per run compared run by run (sign test)."""
    counts = {
        name: [sum(bool(c.intervention) for c in run) for run in runs[(contact, name)]]
        for name, _, _ in SETTINGS
    }
    out = []
    for (a, _, _), (b, _, _) in itertools.combinations(SETTINGS, 2):
        test = sign_test(counts[a], counts[b])
        out.append(
            {
                "contact": contact,
                "a": a,
                "b": b,
                "pairs": test.pairs,
                "a_lower": test.a_lower,
                "b_lower": test.b_lower,
                "ties": test.ties,
                "p_sign": test.p,
            }
        )
    return out
