"""Latent maps (Figs. 3.3 and 3.6): inferred and predicted latent states coloured by the truth.

Inferred latents (smoothed for the structured model, filtered for the multimodal one) are drawn
coloured by each ground-truth state column (pendulum: angle, angular velocity), in 3-D when the
latent space is 3-D as in the dissertation, otherwise on its first principal components.
Predicted latents (condition on ``k`` frames, roll out) are drawn for clean conditioning frames
and for frames with occluding boxes, with and without heteroscedastic weighting (Fig. 3.6).

The returned numbers make the pictures comparable across runs: the R^2 of a linear
least-squares fit from latent to each state column (for angles, to their cosine and sine, as a
ring manifold is the expected shape), for inferred and for predicted latents. Angle columns are
those named ``angle`` (pendulum) or listed in ``angle_columns`` (reacher: shoulder and wrist,
whose names do not say so).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np  # noqa: E402
import torch  # noqa: E402

from robossl.errors import ConfigError  # noqa: E402
from robossl.evaluation import Needs, generator, rng, save_figure, track, write_table  # noqa: E402
from robossl.validation import NonNegativeInt, PositiveInt, Probability  # noqa: E402
from robossl_ssm.corruptions import corrupt  # noqa: E402
from robossl_ssm.dataset import EpisodeDataModule  # noqa: E402
from robossl_ssm.latent import LatentSSM  # noqa: E402

__all__ = ["LatentMap", "angle_indices", "linear_r2", "probe_targets"]


def linear_r2(x: np.ndarray, y: np.ndarray) -> float:
    """R^2 of the least-squares affine fit ``y ~ x W + b`` (``y`` may be 1- or 2-D)."""
    y = y.reshape(len(y), -1)
    X = np.concatenate([x, np.ones((len(x), 1))], 1)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = ((y - X @ coef) ** 2).sum()
    total = ((y - y.mean(0)) ** 2).sum()
    return float(1.0 - resid / total) if total > 0 else float("nan")


def angle_indices(names: list[str], angle_columns: Sequence[int] | None = None) -> set[int]:
    """State columns that are angles: ``angle_columns`` if given, else names holding "angle"."""
    if angle_columns is not None:
        bad = [i for i in angle_columns if not 0 <= int(i) < len(names)]
        if bad:
            raise ConfigError(
                f"latent_map angle_columns {list(angle_columns)} out of range for the state "
                f"columns {names}"
            )
        return {int(i) for i in angle_columns}
    return {i for i, name in enumerate(names) if "angle" in name}


def probe_targets(
    state: np.ndarray, names: list[str], angle_columns: Sequence[int] | None = None
) -> dict[str, np.ndarray]:
    """Probe target per state column: ``(cos, sin)`` for angles, the value otherwise."""
    angles = angle_indices(names, angle_columns)
    out = {}
    for i, name in enumerate(names):
        col = state[:, i]
        out[name] = np.stack([np.cos(col), np.sin(col)], 1) if i in angles else col
    return out


class LatentMap:
    """Linear probes of the true state from the latents, and latent-space plots (Figs 3.3, 3.6).

    Args:
        num_condition: conditioning frames of the predicted latents.
        horizon: predicted steps drawn.
        occluded_frames: how many of the conditioning frames get an occluding box (2 of 4).
        occlusion_level: box area fraction.
        max_batches: held-out batches (None: all).
        max_points: points drawn per panel.
        angle_columns: state columns probed through cos/sin (None: columns named "angle").
    """

    needs = Needs(model=LatentSSM, datamodule=EpisodeDataModule)
    caption = (
        "How much of the true state a linear probe reads from the latents, inferred from "
        "frames and predicted ahead, clean and occluded (Figs. 3.6, 3.13)."
    )
    headline = {
        "inferred/r2/*": "R^2 of a linear probe of the inferred latents (1 = all of it)",
        "predicted/*clean/r2/*": "the same for latents predicted from clean frames",
    }

    def __init__(
        self,
        num_condition: PositiveInt = 4,
        horizon: PositiveInt = 20,
        occluded_frames: NonNegativeInt = 2,
        occlusion_level: Probability = 0.3,
        max_batches: PositiveInt | None = 4,
        max_points: PositiveInt = 4000,
        angle_columns: Sequence[NonNegativeInt] | None = None,
    ):
        if occluded_frames > num_condition:
            raise ConfigError(
                f"latent_map occluded_frames={occluded_frames} exceeds num_condition="
                f"{num_condition}: only conditioning frames are occluded"
            )
        self.k, self.horizon = num_condition, horizon
        self.occluded, self.level = occluded_frames, occlusion_level
        self.max_batches, self.max_points = max_batches, max_points
        self.angle_columns = None if angle_columns is None else [int(i) for i in angle_columns]

    def __call__(self, ctx) -> dict[str, float]:
        """Collect latents, fit the R^2 probes, draw the maps."""
        model = ctx.model
        names = list(ctx.datamodule.state_names)
        inferred, states, predicted = [], [], {}
        gen = generator(ctx)
        batches = ctx.datamodule.test_batches(self.max_batches, ctx.device)
        for batch in track(ctx, batches, "batches", total=self.max_batches):
            N, T = batch["image"].shape[:2]
            names = names or [f"state{i}" for i in range(batch["state"].shape[-1])]
            inferred.append(model.latents(batch).reshape(N * T, -1).cpu())
            states.append(batch["state"].reshape(N * T, -1).cpu())
            horizon = min(self.horizon, T - self.k)
            truth = batch["state"][:, self.k : self.k + horizon].reshape(N * horizon, -1).cpu()
            for label, images, weighting in self._variants(model, batch, gen):
                out = model.predict(batch, self.k, horizon, weighting, images=images)
                acc = predicted.setdefault(label, ([], []))
                acc[0].append(out.predicted.reshape(N * horizon, -1).cpu())
                acc[1].append(truth)
        z, s = torch.cat(inferred).numpy(), torch.cat(states).numpy()
        metrics, rows = {}, []
        for name, target in probe_targets(s, names, self.angle_columns).items():
            metrics[f"inferred/r2/{name}"] = linear_r2(z, target)
        for label, (zs, ss) in predicted.items():
            zp, sp = torch.cat(zs).numpy(), torch.cat(ss).numpy()
            for name, target in probe_targets(sp, names, self.angle_columns).items():
                metrics[f"predicted/{label}/r2/{name}"] = linear_r2(zp, target)
        for k, v in metrics.items():
            rows.append({"metric": k, "value": v})
        write_table(rows, ctx.output_dir, "r2")
        angles = angle_indices(names, self.angle_columns)
        self._draw(ctx, "inferred", {"inferred": (z, s)}, names, angles)
        pred = {k: (torch.cat(v[0]).numpy(), torch.cat(v[1]).numpy()) for k, v in predicted.items()}
        self._draw(ctx, "predicted", pred, names[:1], angles)
        return metrics

    def _variants(self, model, batch, gen):
        """Clean conditioning, then occluded with each weighting the model supports."""
        cond = batch["image"][:, : self.k]
        yield "clean", cond, None
        frames = torch.randperm(self.k, generator=gen)[: self.occluded].tolist()
        occluded = corrupt(cond, "occlusion", self.level, gen, frames=frames)
        if "heteroscedastic" in model.weightings:
            yield "occluded_homoscedastic", occluded, "homoscedastic"
            yield "occluded_heteroscedastic", occluded, "heteroscedastic"
        else:
            yield "occluded", occluded, None

    def _draw(self, ctx, title: str, panels: dict, names: list[str], angles: set[int]) -> None:
        """One row per state column, one column per panel (3-D scatter when n = 3), each
        point a latent coloured by the true state (an angle on a cyclic map, in rad)."""
        from matplotlib.figure import Figure

        cols, rows = len(panels), max(1, len(names))
        three_d = next(iter(panels.values()))[0].shape[1] == 3
        axis = "latent" if next(iter(panels.values()))[0].shape[1] <= 3 else "PC"
        fig = Figure(figsize=(4.4 * cols, 3.6 * rows), layout="constrained")
        points = rng(ctx, f"draw/{title}")
        for c, (label, (z, s)) in enumerate(panels.items()):
            idx = points.permutation(len(z))[: self.max_points]
            proj = _project(z)[idx]
            for r, name in enumerate(names or ["state"]):
                ax = fig.add_subplot(
                    rows, cols, r * cols + c + 1, **({"projection": "3d"} if three_d else {})
                )
                color = s[idx, r] if s.shape[1] > r else None
                sc = ax.scatter(
                    *proj.T[: 3 if three_d else 2],
                    c=color,
                    s=3,
                    cmap="hsv" if r in angles else "viridis",
                )
                ax.set_xlabel(f"{axis} 1")
                ax.set_ylabel(f"{axis} 2")
                if three_d:
                    ax.set_zlabel(f"{axis} 3")
                    ax.set_box_aspect(None, zoom=0.8)  # room for the tick labels in its slot
                ax.set_title(f"{label}: latents coloured by {name}", fontsize=8)
                if color is not None:
                    bar = fig.colorbar(sc, ax=ax, shrink=0.6)
                    bar.set_label(f"true {name}" + (" [rad]" if r in angles else ""))
        save_figure(ctx, fig, title, dpi=90)


def _project(z: np.ndarray) -> np.ndarray:
    """The latents themselves for n <= 3, else their first three principal components."""
    if z.shape[1] <= 3:
        return z if z.shape[1] >= 2 else np.concatenate([z, np.zeros_like(z)], 1)
    centred = z - z.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return centred @ vt[: min(3, vt.shape[0])].T
