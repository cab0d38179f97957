"""Object-position regression from frozen latents (section 3.10.3, Fig. 3.17, Table 3.3).

Ordinary least squares (adequate for the synthetic data, as in the dissertation) maps latent
states to the pushed plate's position. Two probes, both fitted on training sequences and scored
on the held-out ones: from *filtered* latents of the conditioning frames, and from *predicted*
latents (condition on ``k`` frames, roll the learned dynamics with the known controls). Poor
predicted-latent regression means the latent state lacks the object or its dynamics are off.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robossl.errors import ConfigError
from robossl_ssm.evaluators import heldout_batches, require, write_table

__all__ = ["Regression"]


class Regression:
    """Evaluator ``ssm.regression``.

    Args:
        num_condition: conditioning frames (4 synthetic pushing).
        horizon: predicted steps (11).
        target_columns: state columns regressed (plate ``x, y`` = 0, 1).
        unit_scale: factor applied to errors (100: metres to centimetres, as Table 3.3).
        max_train_batches: training batches used to fit the regressors.
        max_batches: held-out batches scored (None: all).
    """

    def __init__(
        self,
        num_condition: int = 4,
        horizon: int = 11,
        target_columns: Sequence[int] = (0, 1),
        unit_scale: float = 100.0,
        max_train_batches: int | None = 16,
        max_batches: int | None = None,
    ):
        self.k, self.horizon = num_condition, horizon
        self.columns, self.scale = list(target_columns), unit_scale
        self.max_train_batches, self.max_batches = max_train_batches, max_batches

    def __call__(self, ctx) -> dict[str, float]:
        """Fit both probes on training latents, report held-out RMSE and mean error."""
        require(ctx, what="regression")
        model = ctx.model.eval()
        device = next(model.parameters()).device
        train = (
            {k: v.to(device) for k, v in b.items()}
            for i, b in enumerate(ctx.datamodule.train_dataloader())
            if self.max_train_batches is None or i < self.max_train_batches
        )
        fit = self._features(model, train)
        test = self._features(model, heldout_batches(ctx, self.max_batches))
        metrics, rows = {}, []
        for probe in ("filtered", "predicted"):
            (x_tr, y_tr), (x_te, y_te) = fit[probe], test[probe]
            X = np.concatenate([x_tr, np.ones((len(x_tr), 1))], 1)
            coef, *_ = np.linalg.lstsq(X, y_tr, rcond=None)
            pred = np.concatenate([x_te, np.ones((len(x_te), 1))], 1) @ coef
            err = np.linalg.norm(pred - y_te, axis=1) * self.scale
            row = {
                "probe": probe,
                "rmse": float(np.sqrt((err**2).mean())),
                "mean_error": float(err.mean()),
                "std_error": float(err.std()),
                "train_points": len(x_tr),
                "test_points": len(x_te),
            }
            rows.append(row)
            for m in ("rmse", "mean_error", "std_error"):
                metrics[f"{probe}/{m}"] = row[m]
                ctx.log.add_scalar(f"eval/{ctx.key}/{probe}/{m}", row[m])
        # reference: always guessing the mean training position (what a latent without the
        # object would give)
        base = fit["predicted"][1].mean(0)
        err = np.linalg.norm(test["predicted"][1] - base, axis=1) * self.scale
        metrics["constant/rmse"] = float(np.sqrt((err**2).mean()))
        rows.append(
            {
                "probe": "constant",
                "rmse": metrics["constant/rmse"],
                "mean_error": float(err.mean()),
                "std_error": float(err.std()),
                "train_points": len(fit["predicted"][1]),
                "test_points": len(err),
            }
        )
        write_table(rows, ctx.output_dir, "regression")
        self._plot(ctx, rows)
        return metrics

    def _features(self, model, batches) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        xs = {"filtered": [], "predicted": []}
        ys = {"filtered": [], "predicted": []}
        for batch in batches:
            T = batch["image"].shape[1]
            horizon = min(self.horizon, T - self.k)
            if horizon < 1:
                raise ConfigError(
                    f"regression: sequences of {T} frames leave no room to predict after "
                    f"num_condition={self.k}; lower num_condition or use longer sequences"
                )
            out = model.predict(batch, self.k, horizon)
            state = batch["state"][..., self.columns]
            pairs = {
                "filtered": (out.filtered, state[:, : self.k]),
                "predicted": (out.predicted, state[:, self.k : self.k + horizon]),
            }
            for probe, (z, y) in pairs.items():
                xs[probe].append(z.reshape(-1, z.shape[-1]).cpu().numpy())
                ys[probe].append(y.reshape(-1, y.shape[-1]).cpu().numpy())
        if not xs["filtered"]:
            raise ConfigError("regression: a loader yielded no batches")
        return {p: (np.concatenate(xs[p]), np.concatenate(ys[p])) for p in xs}

    @staticmethod
    def _plot(ctx, rows) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(4, 3))
        ax.bar(
            [r["probe"] for r in rows],
            [r["mean_error"] for r in rows],
            yerr=[r["std_error"] for r in rows],
            capsize=4,
        )
        ax.set_ylabel("position error")
        fig.tight_layout()
        fig.savefig(ctx.output_dir / "regression.png", dpi=100)
        ctx.log.add_figure(f"eval/{ctx.key}/errors", fig)
        plt.close(fig)
