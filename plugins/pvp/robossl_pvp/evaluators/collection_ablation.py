"""``pvp.collection``: the CCG x TR ablation of the collection cycle, Fig 5.7 (section 5.4.1).

The cycle (:class:`robossl_pvp.collection.Collector`) runs ``num_episodes`` episodes under
each of the four settings: neither compliant control for grasping (CCG) nor tactile
regrasping (TR), each alone, both. The four settings run the same episode seeds, so they meet
the same plates and clearance poses and differ only in how the grasp is made. A failed
episode is one a human would have to fix (put the plate back, restart), so the dissertation's
"episodes collected per intervention" is ``num_episodes / failures`` (128 / 15 ~ 9, 128 / 3 ~
43, and all 128 without a failure).
"""

from __future__ import annotations

from matplotlib.figure import Figure

from robossl import figures
from robossl.evaluation import (
    EvalContext,
    Needs,
    RunParts,
    rng,
    save_figure,
    track,
    write_table,
)
from robossl.sim import episode_seed
from robossl.validation import NonNegativeFloat, PositiveInt
from robossl_pvp.collection import CAUSES, CollectionConfig, Collector
from robossl_pvp.evaluators.placing import check_scene_target

__all__ = ["SETTINGS", "CollectionAblation", "ablation_row"]

#: (name, ccg, tactile regrasp), in the order of Fig 5.7.
SETTINGS = (
    ("naive", False, False),
    ("tr", False, True),
    ("ccg", True, False),
    ("ccg_tr", True, True),
)


def episodes_per_intervention(num_episodes: int, failures: int) -> float:
    """Episodes collected per human intervention: all of them when nothing failed."""
    return num_episodes / max(failures, 1)


def ablation_row(name: str, ccg: bool, tr: bool, causes: list[str | None]) -> dict:
    """One table row of a setting from its episodes' causes (None: collected)."""
    failures = sum(cause is not None for cause in causes)
    row = {"setting": name, "ccg": ccg, "tr": tr, "episodes": len(causes), "failures": failures}
    row["failures_per_episode"] = failures / len(causes)
    row["episodes_per_intervention"] = episodes_per_intervention(len(causes), failures)
    row.update({cause: causes.count(cause) for cause in CAUSES})
    return row


def bar_figure(rows: list[dict]) -> Figure:
    """Failures per setting stacked by cause, episodes per intervention above each bar."""
    fig = Figure(figsize=(5.5, 3.4), layout="constrained")
    ax = fig.subplots()
    names = [row["setting"] for row in rows]
    bottom = [0] * len(rows)
    for cause in CAUSES:
        counts = [row[cause] for row in rows]
        if any(counts):
            ax.bar(names, counts, bottom=bottom, label=cause)
            bottom = [b + c for b, c in zip(bottom, counts, strict=True)]
    for i, row in enumerate(rows):
        per = row["episodes_per_intervention"]
        note = "no intervention" if not row["failures"] else f"1 intervention / {per:.3g} ep."
        ax.text(i, bottom[i], note, ha="center", va="bottom", fontsize=7)
    ax.set_ylabel(f"failures in {rows[0]['episodes']} episodes")
    ax.set_xlabel("setting (CCG: compliant grasp control, TR: tactile regrasp)")
    figures.integer_axis(ax, "y")
    ax.set_title("PvP collection: CCG x TR ablation (Fig 5.7)", fontsize=9)
    if any(bottom):
        ax.legend(fontsize=7)
    return fig


class CollectionAblation:
    """Failures and episodes per intervention of the PvP cycle with and without CCG and TR.

    Args:
        num_episodes: episodes per setting (128 in the dissertation).
        target: the grasp planner's language target.
        grasp_noise_t, grasp_noise_deg: perception error of the planned grasp poses (std
            per axis, metres and degrees; ``CollectionConfig``); 0 plans exact grasps, which
            close centred on the plate and leave CCG nothing to relieve.
    """

    needs = Needs(simulator=True)
    caption = (
        "PvP collection failures by cause in the four CCG x tactile-regrasp settings, on "
        "the same seeds (Fig. 5.7)."
    )
    headline = {
        "*/failures": "episodes of that setting that needed an intervention",
        "*/episodes_per_intervention": "episodes per intervention (higher is better)",
    }

    def __init__(
        self,
        num_episodes: PositiveInt = 128,
        target: str = "plates",
        grasp_noise_t: NonNegativeFloat = 0.0,
        grasp_noise_deg: NonNegativeFloat = 0.0,
    ):
        self.num_episodes, self.target = num_episodes, target
        self.grasp_noise = {"grasp_noise_t": grasp_noise_t, "grasp_noise_deg": grasp_noise_deg}

    def check_run(self, parts: RunParts) -> None:
        """The target must be one the run's scene can hold (checked before training)."""
        check_scene_target(parts.simulator, self.target)

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        """Write ``collection.csv/.md`` and ``collection.png``; return per-setting metrics."""
        base = int(rng(ctx).integers(2**31))
        seeds = [episode_seed(base, k) for k in range(self.num_episodes)]
        rows, metrics = [], {}
        for name, ccg, tr in SETTINGS:
            config = CollectionConfig(
                target=self.target, ccg=ccg, tactile_regrasp=tr, **self.grasp_noise
            )
            collector = Collector(ctx.simulator(), config)
            episodes = track(ctx, seeds, f"episodes ({name})")
            causes = [collector.collect_episode(seed).cause for seed in episodes]
            row = ablation_row(name, ccg, tr, causes)
            rows.append(row)
            metrics[f"{name}/failures"] = row["failures"]
            metrics[f"{name}/episodes_per_intervention"] = row["episodes_per_intervention"]
            metrics.update({f"{name}/{c}": row[c] for c in CAUSES if row[c]})
        title = (
            f"PvP collection over {self.num_episodes} episodes per setting (same seeds), "
            f"failures by cause; episodes per intervention = episodes / failures (Fig 5.7)."
        )
        write_table(rows, ctx.output_dir, "collection", title=title, float_format=".3g")
        save_figure(ctx, bar_figure(rows), "collection")
        return metrics
