"""Object-position regression from frozen latents (section 3.10.3, Fig. 3.17, Table 3.3).

Ordinary least squares (adequate for the synthetic data, as in the dissertation) maps latent
states to the pushed plate's position. Two probes, both fitted on training sequences and scored
on the held-out ones: from *filtered* latents of the conditioning frames, and from *predicted*
latents (condition on ``k`` frames, roll the learned dynamics with the known controls). Poor
predicted-latent regression means the latent state lacks the object or its dynamics are off.

Two diagnostics beside Table 3.3's linear probe say *why* one latent space probes worse than
another: an MLP probe (is the plate there but not linearly arranged?) and a probe for the
pusher tip from proprioception (what the latent spends its dimensions on).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Literal

import numpy as np
from annotated_types import MinLen

from robossl import figures
from robossl.errors import ConfigError
from robossl.evaluation import Needs, save_figure, write_table
from robossl.validation import NonNegativeInt, PositiveFloat, PositiveInt
from robossl_ssm.dataset import EpisodeDataModule
from robossl_ssm.evaluators.weighting import metric_key
from robossl_ssm.latent import LatentSSM

__all__ = ["Regression", "fit_predict"]

Probe = Literal["linear", "mlp"]


class Regression:
    """Object-position regression from the latents of each modality set (Table 3.3).

    Args:
        num_condition: conditioning frames (4 synthetic pushing).
        horizon: predicted steps (11).
        target_columns: state columns regressed (plate ``x, y`` = 0, 1).
        unit_scale: factor applied to errors (100: metres to centimetres, as Table 3.3).
        max_train_batches: training batches used to fit the regressors.
        max_batches: held-out batches scored (None: all).
        probes: ``linear`` (least squares, the synthetic data's probe) and/or ``mlp`` (a
            scikit-learn MLP on standardised latents, fixed seed: the MIT data's probe).
        mlp_hidden: hidden layer sizes of the MLP probe (the MIT data's: one layer of 50).
        pusher_columns: also probe these columns of the last proprioceptive sample of each
            frame (the pusher tip: 0, 1); None: plate only.
    """

    needs = Needs(model=LatentSSM, datamodule=EpisodeDataModule)
    caption = (
        "Plate position read from the latents by a probe, filtered and predicted, beside "
        "always guessing the mean position (Fig. 3.17a, Table 3.3)."
    )
    headline = {
        "filtered/rmse": "plate position RMSE from filtered latents (unit_scale: cm)",
        "predicted/rmse": "the same from latents predicted ahead",
        "constant/rmse": "baseline: the mean training position",
    }

    def __init__(
        self,
        num_condition: PositiveInt = 4,
        horizon: PositiveInt = 11,
        target_columns: Sequence[NonNegativeInt] = (0, 1),
        unit_scale: PositiveFloat = 100.0,
        max_train_batches: PositiveInt | None = 16,
        max_batches: PositiveInt | None = None,
        probes: Annotated[Sequence[Probe], MinLen(1)] = ("linear",),
        mlp_hidden: Annotated[Sequence[PositiveInt], MinLen(1)] = (64, 64),
        pusher_columns: Sequence[NonNegativeInt] | None = None,
    ):
        self.k, self.horizon = num_condition, horizon
        self.columns, self.scale = list(target_columns), unit_scale
        self.max_train_batches, self.max_batches = max_train_batches, max_batches
        self.probes, self.mlp_hidden = list(probes), tuple(mlp_hidden)
        self.pusher_columns = None if pusher_columns is None else list(pusher_columns)

    def __call__(self, ctx) -> dict[str, float]:
        """Fit the probes on training latents, report held-out RMSE and mean error."""
        model = ctx.model
        data = ctx.datamodule
        fit = self._features(model, data.train_batches(self.max_train_batches, ctx.device))
        test = self._features(model, data.test_batches(self.max_batches, ctx.device))
        metrics, rows = {}, []
        for target in fit:
            for probe in self.probes:
                for latents in ("filtered", "predicted"):
                    (x_tr, y_tr), (x_te, y_te) = fit[target][latents], test[target][latents]
                    guess = fit_predict(probe, x_tr, y_tr, x_te, self.mlp_hidden)
                    err = np.linalg.norm(guess - y_te, axis=1)
                    row = _error_row(err * self.scale, len(x_tr))
                    rows.append({"target": target, "probe": probe, "latents": latents, **row})
                    # Table 3.3's linear plate probe keeps the short names
                    prefix = metric_key(
                        "" if target == "plate" else target, "" if probe == "linear" else probe
                    )
                    for m in ("rmse", "mean_error", "std_error"):
                        name = metric_key(prefix, latents, m)
                        metrics[name] = row[m]
        # reference: always guessing the mean training position (what a latent without the
        # object would give)
        for target in fit:
            y_tr, y_te = fit[target]["predicted"][1], test[target]["predicted"][1]
            err = np.linalg.norm(y_te - y_tr.mean(0), axis=1) * self.scale
            row = _error_row(err, len(y_tr))
            name = metric_key("" if target == "plate" else target, "constant", "rmse")
            metrics[name] = row["rmse"]
            rows.append({"target": target, "probe": "constant", "latents": "-", **row})
        write_table(rows, ctx.output_dir, "regression")
        self._plot(ctx, rows)
        return metrics

    def _features(self, model, batches) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
        """``{target: {latents: (X, Y)}}`` over the batches; targets plate (and pusher)."""
        pairs: dict[tuple[str, str], tuple[list, list]] = {}
        for batch in batches:
            T = batch["image"].shape[1]
            horizon = min(self.horizon, T - self.k)
            if horizon < 1:
                raise ConfigError(
                    f"regression: sequences of {T} frames leave no room to predict after "
                    f"num_condition={self.k}; lower num_condition or use longer sequences"
                )
            out = model.predict(batch, self.k, horizon)
            targets = {"plate": batch["state"][..., self.columns]}
            if self.pusher_columns is not None:
                if "proprio" not in batch:
                    raise ConfigError(
                        "regression: pusher_columns needs the proprioception stream of the "
                        "pushing data set; set pusher_columns: null for other data"
                    )
                targets["pusher"] = batch["proprio"][:, :, -1][..., self.pusher_columns]
            for target, y in targets.items():
                for latents, z, span in (
                    ("filtered", out.filtered, slice(0, self.k)),
                    ("predicted", out.predicted, slice(self.k, self.k + horizon)),
                ):
                    xs, ys = pairs.setdefault((target, latents), ([], []))
                    xs.append(z.reshape(-1, z.shape[-1]).cpu().numpy())
                    ys.append(y[:, span].reshape(-1, y.shape[-1]).cpu().numpy())
        if not pairs:
            raise ConfigError("regression: a loader yielded no batches")
        result: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
        for (target, latents), (xs, ys) in pairs.items():
            result.setdefault(target, {})[latents] = (np.concatenate(xs), np.concatenate(ys))
        return result

    def _plot(self, ctx, rows) -> None:
        """Plate-position error of each probe and latent set, mean and std over test steps."""
        fig, axes = figures.new_figure(1, 1, panel=(4.4, 3.0))
        ax = axes[0, 0]
        rows = [r for r in rows if r["target"] == "plate"]
        ax.bar(
            [f"{r['probe']}\n{r['latents']}" for r in rows],
            [r["mean_error"] for r in rows],
            yerr=[r["std_error"] for r in rows],
            capsize=4,
            color=figures.colors(len(rows)),
        )
        ax.set(xlabel="probe, latents", ylabel=f"plate position error [{_unit(self.scale)}]")
        save_figure(ctx, fig, "regression", dpi=100)


def fit_predict(
    probe: str,
    x_tr: np.ndarray,
    y_tr: np.ndarray,
    x_te: np.ndarray,
    mlp_hidden: Sequence[int] = (64, 64),
) -> np.ndarray:
    """Fit a probe from latents to targets on the training points; predict the test points."""
    if probe == "linear":
        coef, *_ = np.linalg.lstsq(np.c_[x_tr, np.ones(len(x_tr))], y_tr, rcond=None)
        return np.c_[x_te, np.ones(len(x_te))] @ coef
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    mlp = MLPRegressor(hidden_layer_sizes=tuple(mlp_hidden), max_iter=2000, random_state=0)
    net = make_pipeline(StandardScaler(), mlp)
    return net.fit(x_tr, y_tr).predict(x_te)


def _error_row(err: np.ndarray, train_points: int) -> dict[str, float]:
    return {
        "rmse": float(np.sqrt((err**2).mean())),
        "mean_error": float(err.mean()),
        "std_error": float(err.std()),
        "train_points": train_points,
        "test_points": len(err),
    }


def _unit(scale: float) -> str:
    """The length unit of errors in metres times ``scale``."""
    return {1.0: "m", 100.0: "cm", 1000.0: "mm"}.get(float(scale), f"m x {scale:g}")
