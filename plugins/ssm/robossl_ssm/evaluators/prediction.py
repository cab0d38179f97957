"""Image prediction quality by horizon (sections 3.9.1, 3.9.2, 3.10.2; Figs. 3.5, 3.14, Table 3.1).

Condition on ``k`` frames (optionally corrupted: noise, occluding boxes, blank frames), roll the
latent dynamics with the recorded controls and decode; compare each predicted frame to the
ground truth with the squared error summed over pixels (SE), SSIM (Gaussian window 11,
sigma 1.5, data range 1; torchmetrics) and PSNR. ``rmse`` is ``sqrt(mean SE)``, the
per-image Frobenius error of Table 3.1 (an RMSE of 3.2 there goes with a PSNR near 28.6).
The row ``last_frame`` is a reference: the last clean conditioning frame repeated, the score of
a model that knows the scene but not its motion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Literal, NotRequired

import torch
from matplotlib.figure import Figure
from torchmetrics.functional.image import structural_similarity_index_measure  # noqa: E402
from typing_extensions import TypedDict  # noqa: E402  (pydantic needs it before Python 3.12)

from robossl import figures
from robossl.errors import ConfigError  # noqa: E402
from robossl.evaluation import Needs, generator, save_figure, track, write_table  # noqa: E402
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveInt  # noqa: E402
from robossl_ssm.corruptions import corrupt  # noqa: E402
from robossl_ssm.dataset import EpisodeDataModule
from robossl_ssm.evaluators.weighting import metric_key, weighting_modes  # noqa: E402
from robossl_ssm.latent import LatentSSM, Weighting  # noqa: E402

__all__ = ["Corruption", "Prediction", "image_metrics"]


class Corruption(TypedDict):
    """One corruption of the conditioning frames (:func:`robossl_ssm.corruptions.corrupt`)."""

    kind: Literal["noise", "occlusion", "dropped"]
    level: NonNegativeFloat
    frames: NotRequired[list[NonNegativeInt]]


DEFAULT_CONDITIONS = {
    "clean": [],
    "noise": [{"kind": "noise", "level": 0.3, "frames": [1]}],
    "occlusion": [{"kind": "occlusion", "level": 0.3, "frames": [3]}],
    "dropped": [{"kind": "dropped", "level": 1.0, "frames": [1, 3]}],
}


def image_metrics(pred: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
    """SE, SSIM and PSNR per frame for ``(N, H, C, 64, 64)`` images in [0, 1] -> ``(N, H)``."""
    N, H = pred.shape[:2]
    p, t = pred.reshape(N * H, *pred.shape[2:]), target.reshape(N * H, *target.shape[2:])
    se = (p - t).pow(2).flatten(1).sum(-1)
    mse = (se / p[0].numel()).clamp_min(1e-10)
    ssim = structural_similarity_index_measure(
        p, t, gaussian_kernel=True, sigma=1.5, kernel_size=11, data_range=1.0, reduction="none"
    )
    psnr = 10.0 * torch.log10(1.0 / mse)
    return {k: v.reshape(N, H) for k, v in {"se": se, "ssim": ssim, "psnr": psnr}.items()}


class Prediction:
    """Prediction error (SE, SSIM, PSNR) by horizon from clean and corrupted frames (Table 3.1).

    Args:
        num_condition: frames to condition on (4 in the dissertation).
        horizon: frames to predict (20 pendulum, 11 pushing).
        conditions: name -> list of corruptions ``{kind, level, frames}`` applied in order to
            the conditioning frames (``frames`` index them); ``clean`` is an empty list.
        weightings: None (the model as configured) or a subset of ``heteroscedastic`` /
            ``homoscedastic`` to evaluate one model both ways.
        max_batches: held-out batches to use (None: all).
        num_strips: sequences drawn as image strips per condition.
    """

    needs = Needs(model=LatentSSM, datamodule=EpisodeDataModule)
    caption = (
        "Image prediction from 4 conditioning frames, clean and corrupted, by horizon "
        "(Fig. 3.5, Table 3.1), beside repeating the last clean frame."
    )
    headline = {
        "clean/*psnr": "PSNR of clean-conditioned predictions [dB], higher is better",
        "clean/*ssim": "SSIM of clean-conditioned predictions (1 = identical)",
        "occlusion/*psnr": "PSNR with an occluded conditioning frame [dB]",
        "last_frame/psnr": "baseline: the last clean frame repeated [dB]",
    }

    def __init__(
        self,
        num_condition: PositiveInt = 4,
        horizon: PositiveInt = 20,
        conditions: Mapping[str, Sequence[Corruption]] | None = None,
        weightings: Sequence[Weighting] | None = None,
        max_batches: PositiveInt | None = None,
        num_strips: NonNegativeInt = 2,
    ):
        self.k, self.horizon = num_condition, horizon
        self.conditions = dict(DEFAULT_CONDITIONS if conditions is None else conditions)
        self.weightings, self.max_batches, self.num_strips = weightings, max_batches, num_strips

    def __call__(self, ctx) -> dict[str, float]:
        """Run every condition and weighting on the held-out set; write tables and figures."""
        model = ctx.model
        modes = weighting_modes(model, self.weightings)
        weighted = "heteroscedastic" in model.weightings
        scores: dict[tuple[str, str], dict[str, list]] = {}
        strips, alphas = {}, {}
        batches = ctx.datamodule.test_batches(self.max_batches, ctx.device)
        for b, batch in enumerate(track(ctx, batches, "batches", total=self.max_batches)):
            for c, (name, spec) in enumerate(self.conditions.items()):
                gen = generator(ctx, f"batch{b}/{name}")  # the same boxes for every weighting
                cond = self._corrupt(batch["image"][:, : self.k], spec, gen)
                target = batch["image"][:, self.k : self.k + self.horizon]
                if c == 0:  # reference: repeat the last clean conditioning frame
                    last = batch["image"][:, self.k - 1 : self.k].expand_as(target)
                    acc = scores.setdefault(("last_frame", ""), {"se": [], "ssim": [], "psnr": []})
                    for k, v in image_metrics(last, target).items():
                        acc[k].append(v.cpu())
                if weighted:
                    alphas.setdefault(name, []).append(model.frame_weights(cond).cpu())
                for label, weighting in modes:
                    out = model.predict(batch, self.k, self.horizon, weighting, images=cond)
                    m = image_metrics(out.images.clamp(0, 1), target)
                    acc = scores.setdefault((name, label), {"se": [], "ssim": [], "psnr": []})
                    for k, v in m.items():
                        acc[k].append(v.cpu())
                    if b == 0:
                        clean = batch["image"][:, : self.k]
                        strips.setdefault(name, {"gt": (cond, clean, target)})[label] = out.images
        if not scores:
            raise ConfigError("prediction: the held-out loader yielded no batches")
        metrics = self._report(ctx, scores, strips)
        if alphas:
            metrics.update(self._report_alpha(ctx, alphas))
        return metrics

    def _report_alpha(self, ctx, alphas) -> dict[str, float]:
        """Mean heteroscedastic weight (eq. 3.20) of each conditioning frame, per condition."""
        rows, metrics = [], {}
        for name, parts in alphas.items():
            mean = torch.cat(parts).mean(0)
            rows.append(
                {"condition": name, **{f"frame{i + 1}": float(a) for i, a in enumerate(mean)}}
            )
            metrics[f"{name}/alpha_min"] = float(mean.min())
        write_table(rows, ctx.output_dir, "alpha")
        return metrics

    @staticmethod
    def _corrupt(images, spec, gen):
        out = images
        for c in spec:
            out = corrupt(out, c["kind"], float(c["level"]), gen, frames=c.get("frames"))
        return out

    def _report(self, ctx, scores, strips) -> dict[str, float]:
        metrics, summary, per_step = {}, [], []
        for (name, label), acc in scores.items():
            se, ssim, psnr = (torch.cat(acc[k]) for k in ("se", "ssim", "psnr"))
            row = {
                "condition": name,
                "weighting": label or "model",
                "rmse": float(se.mean().sqrt()),
                "se": float(se.mean()),
                "ssim": float(ssim.mean()),
                "ssim_std": float(ssim.std()),
                "psnr": float(psnr.mean()),
                "psnr_std": float(psnr.std()),
            }
            summary.append(row)
            for metric in ("rmse", "se", "ssim", "psnr"):
                metrics[metric_key(name, label, metric)] = row[metric]
            for h in range(se.shape[1]):
                per_step.append(
                    {
                        "condition": name,
                        "weighting": label or "model",
                        "step": h + 1,
                        "se": float(se[:, h].mean()),
                        "ssim": float(ssim[:, h].mean()),
                        "psnr": float(psnr[:, h].mean()),
                    }
                )
        write_table(summary, ctx.output_dir, "summary")
        write_table(per_step, ctx.output_dir, "per_step")
        self._plot_steps(ctx, per_step)
        self._plot_strips(ctx, strips)
        return metrics

    def _plot_steps(self, ctx, per_step) -> None:
        """SE, SSIM and PSNR by prediction step, one curve per condition and weighting."""
        fig, axes = figures.new_figure(1, 3, panel=(3.4, 2.8))
        curves = sorted({(r["condition"], r["weighting"]) for r in per_step})
        palette = figures.colors(len(curves))
        labels = {"se": "SE (sum over pixels)", "ssim": "SSIM", "psnr": "PSNR [dB]"}
        for (cond, w), color in zip(curves, palette, strict=True):
            rows = [r for r in per_step if (r["condition"], r["weighting"]) == (cond, w)]
            for ax, m in zip(axes[0], labels, strict=True):
                ax.plot(
                    [r["step"] for r in rows],
                    [r[m] for r in rows],
                    color=color,
                    label=f"{cond}, {w}",
                )
        for ax, label in zip(axes[0], labels.values(), strict=True):
            ax.set(xlabel="prediction step", ylabel=label)
            figures.integer_axis(ax, "x")
            figures.mark_identical(ax)
        figures.figure_legend(fig, axes[0, 0], title="condition, weighting")
        save_figure(ctx, fig, "per_step", dpi=100)

    def _plot_strips(self, ctx, strips) -> None:
        for name, rows in strips.items():
            cond, clean, target = rows["gt"]
            preds = {k: v for k, v in rows.items() if k != "gt"}
            for i in range(min(self.num_strips, cond.shape[0])):
                seen = cond[i].nan_to_num(0.0)
                truth = torch.cat([clean[i], target[i]])
                fig = _strip(seen, truth, {k or "model": v[i] for k, v in preds.items()}, name)
                save_figure(ctx, fig, f"strip_{name}_{i}", dpi=80)


#: frames per row of a strip: readable at TensorBoard's default image size
STRIP_FRAMES = 8


def _strip(seen: torch.Tensor, truth: torch.Tensor, preds: dict[str, torch.Tensor], name: str):
    """Frames in blocks of :data:`STRIP_FRAMES`; in each block the rows are the input as the
    model saw it (``name``'s corruption; conditioning frames only), the clean truth, and
    each prediction (predicted frames only). Frame numbers count from 1."""
    k, T = seen.shape[0], truth.shape[0]
    labels = [f"input ({name})", "truth", *(f"predicted, {p}" for p in preds)]
    blocks = math.ceil(T / STRIP_FRAMES)
    rows = len(labels) * blocks
    fig = Figure(figsize=(0.85 * STRIP_FRAMES + 1.3, 0.85 * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, STRIP_FRAMES, squeeze=False)
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_visible(False)
    for t in range(T):
        block, col = divmod(t, STRIP_FRAMES)
        top = block * len(labels)
        frames = [seen[t] if t < k else None, truth[t]]
        frames += [p[t - k] if t >= k else None for p in preds.values()]
        for r, frame in enumerate(frames):
            if frame is not None:
                axes[top + r, col].imshow(frame[0].cpu(), cmap="gray", vmin=0, vmax=1)
        axes[top, col].set_title(f"t={t + 1}" + (" (cond.)" if t < k else ""), fontsize=6)
    for block in range(blocks):
        for r, label in enumerate(labels):
            axes[block * len(labels) + r, 0].set_ylabel(label, fontsize=6, rotation=0, ha="right")
    fig.suptitle(f"Prediction from {k} frames ({name} conditioning), {T - k} predicted", fontsize=8)
    return fig
