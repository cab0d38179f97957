"""``pvp.data_efficiency``: placing success against the number of demonstrations, Fig 5.8
(section 5.4.3), PvP demonstrations against a kinesthetic baseline.

The evaluator collects ``max(sizes)`` demonstrations of each kind on the run's simulator:
PvP's reversed retrievals (:func:`~robossl_pvp.collection.collect_demos`, CCG and TR on)
and scripted kinesthetic ones (:mod:`robossl_pvp.kinesthetic`: longer, more variable
paths and timing, as a person's hand guiding gives). For every size ``n`` it trains a fresh
small :class:`~robossl_pvp.policy.BCPolicy` on the first ``n`` demonstrations of each kind
(nested subsets, so a larger set only adds data) and measures its placing success with
``pvp.placing``'s rollouts, every model from the same picks. The run's own model is not
used: Fig 5.8 needs one model per kind and size, and they must not differ in anything but
their data.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import torch
from matplotlib.figure import Figure
from torch.utils.data import DataLoader

from robossl.errors import ConfigError
from robossl.evaluation import (
    EvalContext,
    Needs,
    RunParts,
    generator,
    rng,
    save_figure,
    write_table,
)
from robossl.sim import episode_seed
from robossl.validation import NonNegativeInt, PositiveFloat, PositiveInt
from robossl_pvp.collection import CollectionConfig, Collector, collect_demos
from robossl_pvp.dataset import FrameWindows
from robossl_pvp.demos import DemoFile, DemoWriter
from robossl_pvp.evaluators.placing import Placing
from robossl_pvp.kinesthetic import KinestheticConfig, record_demo
from robossl_pvp.policy import BCPolicy

__all__ = ["SOURCES", "DataEfficiency", "curve_figure"]

SOURCES = ("pvp", "kinesthetic")


def curve_figure(rows: list[dict]) -> Figure:
    """Success rate against demonstrations, one line per source (Fig 5.8)."""
    fig = Figure(figsize=(4.6, 3.2))
    ax = fig.subplots()
    for source in SOURCES:
        points = sorted((r["demos"], r["success_rate"]) for r in rows if r["source"] == source)
        if points:
            ax.plot(*zip(*points, strict=True), marker="o", label=source)
    ax.set_xlabel("demonstrations")
    ax.set_ylabel("placing success rate")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("PvP vs kinesthetic demonstrations (Fig 5.8)", fontsize=9)
    ax.legend(fontsize=7)
    return fig


class DataEfficiency:
    """Placing success of BC policies trained on n PvP or n kinesthetic demonstrations.

    Args:
        sizes: the numbers of demonstrations, one model per size and source.
        num_rollouts: placing rollouts per model (``pvp.placing``'s).
        max_steps: policy steps of one rollout.
        num_open: open-gripper steps ending a demonstration and a rollout (eq 5.5's N).
        max_pick_attempts: picks tried per rollout before giving up.
        target: the language target of the picks.
        noise: noise-augmented PvP collection (section 5.3.2).
        max_attempts: episodes tried per source to collect ``max(sizes)`` demonstrations
            (None: 4 x max(sizes)).
        num_workers: processes of the PvP collection (0: this process).
        epochs: training epochs of each model.
        batch_size: training samples per batch.
        lr: Adam learning rate.
        head, width, hidden: the models' ``pvp.bc`` head, ResNet width and MLP widths.
        length_ratio: kinesthetic over PvP mean length (5.4.3: 41.66 / 29.41).
        length_cv: coefficient of variation of the kinesthetic length (5.69 / 41.66).
    """

    needs = Needs(simulator=True)

    def __init__(
        self,
        sizes: Sequence[PositiveInt] = (1, 2),
        num_rollouts: PositiveInt = 4,
        max_steps: PositiveInt = 40,
        num_open: PositiveInt = 5,
        max_pick_attempts: PositiveInt = 4,
        target: str = "plates",
        noise: bool = False,
        max_attempts: PositiveInt | None = None,
        num_workers: NonNegativeInt = 0,
        epochs: PositiveInt = 5,
        batch_size: PositiveInt = 16,
        lr: PositiveFloat = 1e-3,
        head: Literal["gaussian", "gmm"] = "gmm",
        width: PositiveInt = 16,
        hidden: Sequence[PositiveInt] = (128, 128),
        length_ratio: PositiveFloat = 41.66 / 29.41,
        length_cv: PositiveFloat = 5.69 / 41.66,
    ):
        if not sizes:
            raise ConfigError("pvp.data_efficiency: `sizes` is empty; give the demo counts")
        self.sizes = sorted({int(n) for n in sizes})
        self.placing = Placing(num_rollouts, max_steps, num_open, max_pick_attempts, target)
        self.collection = CollectionConfig(target=target, noise=noise, num_open=num_open)
        self.max_attempts = max_attempts or 4 * self.sizes[-1]
        self.num_workers, self.epochs = num_workers, epochs
        self.batch_size, self.lr = batch_size, lr
        self.model_args = {"head": head, "width": width, "hidden": [int(h) for h in hidden]}
        self.kinesthetic = KinestheticConfig(length_ratio=length_ratio, length_cv=length_cv)

    def check_run(self, parts: RunParts) -> None:
        """The target must be one the run's scene can hold (checked before training)."""
        self.placing.check_run(parts)

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        """Write the demonstrations, ``data_efficiency.csv/.md`` and the curve."""
        base = int(rng(ctx, "collection").integers(2**31))
        demos = {"pvp": self._pvp(ctx, base)}
        pvp_steps = float(np.mean([len(a) for a in demos["pvp"][1]])) - self.collection.num_open
        demos["kinesthetic"] = self._kinesthetic(ctx, base, pvp_steps)
        collector = Collector(ctx.simulator(), CollectionConfig(target=self.placing.target))
        device = ctx.device or torch.device("cpu")
        rows, metrics = [], {}
        for source, (frames, actions) in demos.items():
            lengths = [len(a) for a in actions]
            metrics[f"{source}/mean_length"] = float(np.mean(lengths))
            metrics[f"{source}/std_length"] = float(np.std(lengths))
            for n in self.sizes:
                model = self._train(ctx, f"{source}/{n}", frames[:n], actions[:n], device)
                runs, _, pick_failures = self.placing.rollouts(
                    model, collector, rng(ctx, "rollouts")
                )
                successes = sum(r["success"] for r in runs)
                rows.append(
                    {
                        "source": source,
                        "demos": n,
                        "success_rate": successes / len(runs),
                        "successes": successes,
                        "rollouts": len(runs),
                        "pick_failures": pick_failures,
                        "mean_error_cm": float(np.mean([r["error_cm"] for r in runs])),
                    }
                )
                metrics[f"{source}/{n}/success_rate"] = successes / len(runs)
        title = (
            f"Placing success vs demonstrations (Fig 5.8): one {self.model_args['head']} BC "
            f"policy per source and size, {self.placing.num_rollouts} rollouts each from the "
            f"same picks. Mean length: PvP {metrics['pvp/mean_length']:.1f} steps, "
            f"kinesthetic {metrics['kinesthetic/mean_length']:.1f} steps."
        )
        write_table(rows, ctx.output_dir, "data_efficiency", title=title, float_format=".3g")
        save_figure(ctx, curve_figure(rows), "data_efficiency")
        return metrics

    # -- demonstrations ----------------------------------------------------------------------
    def _pvp(self, ctx: EvalContext, base: int) -> tuple[list, list]:
        """PvP demonstrations by the collection of ``pvp.demos``, kept in the output folder."""
        path = ctx.output_dir / "pvp_demos.hdf5"
        env_args = {"source": "pvp", "seed": base}
        collect_demos(
            ctx.simulator,
            path,
            self.sizes[-1],
            self.collection,
            base,
            env_args,
            self.max_attempts,
            self.num_workers,
            valid_fraction=0.0,
            progress=False,
        )
        return _episodes(DemoFile(path, action_dim=7), self.sizes[-1])

    def _kinesthetic(self, ctx: EvalContext, base: int, pvp_steps: float) -> tuple[list, list]:
        """Scripted kinesthetic demonstrations from the picks of their own episode seeds."""
        path = ctx.output_dir / "kinesthetic_demos.hdf5"
        writer = DemoWriter(path, {"source": "kinesthetic", "seed": base}, valid_fraction=0.0)
        collector = Collector(ctx.simulator(), self.collection)
        episode = writer.num_demos + sum(writer.failures().values())
        while writer.num_demos < self.sizes[-1]:
            if episode >= self.max_attempts:
                raise ConfigError(
                    f"pvp.data_efficiency: {writer.num_demos} of {self.sizes[-1]} kinesthetic "
                    f"demonstrations in {episode} episodes (failures {writer.failures()}); "
                    f"raise evaluators.<key>.max_attempts"
                )
            seed = episode_seed(base + 1, episode)
            cause, obs, actions = record_demo(
                collector, seed, pvp_steps, self.kinesthetic, self.collection.num_open
            )
            if cause is None:
                writer.add(obs, actions, attrs={"episode": episode, "seed": seed})
            else:
                writer.count_failure(cause)
            episode += 1
        return _episodes(DemoFile(path, action_dim=7), self.sizes[-1])

    # -- models ------------------------------------------------------------------------------
    def _train(self, ctx: EvalContext, stream: str, frames, actions, device) -> BCPolicy:
        """A fresh policy trained on these demonstrations, seeded by ``stream``, in eval mode."""
        seed = int(generator(ctx, stream).initial_seed())
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            model = BCPolicy(lr=self.lr, **self.model_args)
        stacked = np.concatenate(actions)
        model.set_action_stats(stacked.min(0), stacked.max(0))
        model.to(device).train()
        loader = DataLoader(
            FrameWindows(frames, actions),
            self.batch_size,
            shuffle=True,
            generator=generator(ctx, f"{stream}/batches"),
        )
        optimizer = model.configure_optimizers()
        for _ in range(self.epochs):
            for batch in loader:
                loss = model.loss(batch["frames"].to(device), batch["action"].to(device))
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
        return model.eval()


def _episodes(demos: DemoFile, num: int) -> tuple[list, list]:
    """The first ``num`` episodes' wrist frames and actions."""
    episodes = [demos.episode(i, ["wrist_rgb"]) for i in range(num)]
    return [e.obs["wrist_rgb"] for e in episodes], [e.actions for e in episodes]
