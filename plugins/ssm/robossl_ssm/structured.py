"""The structured sequential latent variable model (sections 3.4 and 3.5).

Images ``x_t`` are encoded into low-dimensional measurements ``a_t ~ q(a_t | x_t)`` (eq. 3.10);
a linear Gaussian SSM over latent states ``z_t`` explains the measurements (eqs. 3.7-3.9), with
local matrices ``A_t, B_t, C_t`` mixed by a GRU that reads the previous *state* and control
(eq. 3.12), so the dynamics stay decoupled from the measurements.

Training maximises the ELBO of eq. 3.17. Its second expectation, over the exact smoothing
posterior ``p(z | a, u)``, is ``log p(a|z) + log p(z|u) - log p(z|a,u)``; for an exact
posterior that equals ``log p(a_{1:T} | u)`` for *every* sample ``z``, which the Kalman filter
returns in closed form. We use that value directly: the same objective without sampling noise.

Heteroscedastic weighting (section 3.5, eq. 3.20): at inference, each measurement's precision
is scaled by ``alpha_t = log(1 + Lbar_train / L_t)``, where ``L_t`` is the frame's
reconstruction error and ``Lbar_train`` the mean error over the ``N`` images of the training
set. It is a statistic of trained weights, so it is measured once, when training ends, over every
frame of the training set, by :meth:`StructuredSSM.after_fit`: the runner's after-fit hook
(:mod:`robossl.after_fit`) calls it with the weights of each checkpoint the run kept and saves
the ``reference_error`` buffer in that checkpoint, so the weights a run evaluates carry their
own value. We follow the dissertation (precision times alpha); the authors' released code instead
multiplied the covariance by ``10 log(1 + L_t / Lbar)``.

Stepping the filter one control at a time, for the MPC, is :mod:`robossl_ssm.stepping`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor

from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt
from robossl_ssm.action_metric import ActionMetric
from robossl_ssm.latent import WEIGHTINGS, LatentSSM, Weighting
from robossl_ssm.lgssm import FilterSmoothResult, filter_smooth, matvec
from robossl_ssm.networks import (
    Gaussian,
    ImageDecoder,
    ImageEncoder,
    LatentRollout,
    LocalMatrices,
    MatrixMixture,
    check_image_batch,
    sanitize_frames,
)
from robossl_ssm.stepping import Belief, BeliefStepping

__all__ = ["StructuredInference", "StructuredSSM"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StructuredInference:
    """Everything one inference pass over a window computes.

    Attributes:
        measurements: ``(N, T, l)`` encoder means ``a_t``.
        noise: ``(N, T, l, l)`` measurement covariances ``R_t`` used (after weighting).
        alpha: ``(N, T)`` heteroscedastic weights (ones when weighting is off).
        error: ``(N, T)`` reconstruction errors ``L_t``.
        observed: ``(N, T)`` bool, False for frames with non-finite pixels.
        A, B, C: ``(N, T, n, n)``, ``(N, T, n, m)``, ``(N, T, l, n)`` local matrices.
        result: the :func:`filter_smooth` output (filtered and smoothed moments).
        belief: the filter state after the last frame.
    """

    measurements: Tensor
    noise: Tensor
    alpha: Tensor
    error: Tensor
    observed: Tensor
    A: Tensor
    B: Tensor
    C: Tensor
    result: FilterSmoothResult
    belief: Belief


class StructuredSSM(L.LightningModule, LatentSSM, BeliefStepping):
    """Structured SLV model: conv VAE around an RNN-weighted LGSSM with Kalman/RTS inference.

    Args:
        action_dim: control size m (pendulum 1, reacher and pushing 2).
        dim_a: measurement size l (pendulum 2, reacher 4).
        dim_z: latent state size n (pendulum 3, reacher 10).
        num_bases: K base matrices mixed by the GRU (15).
        hidden_size: GRU units (section 3.8: 256; the authors' pendulum code: 128).
        lr: Adam learning rate (3e-4).
        window: training sub-sequence length cut at random from each sequence (16).
        heteroscedastic: weight measurements by eq. 3.20 at inference.
        transition_noise: Q = transition_noise * I (0.08).
        emission_noise: R = emission_noise * I (1.0).
        initial_cov: P0 = initial_cov * I (20).
        image_channels: 1 for grayscale.
        likelihood: ``bernoulli`` (logits, BCE) or ``gaussian`` (unit-variance, squared error).
        rnn_grad_clip: gradient-norm clip of the transition network (the GRU, its mixing layer
            and the base matrices) only, as section 3.8 (0.5; None: off).
        weight_norm: weight normalisation on every layer except the GRU (section 3.8): the
            encoder, the decoder and the transition's mixing layer.
        kl_warmup_steps: ramp the weight of the latent terms (``-log q(a|x)`` and
            ``log p(a|u)``) linearly from 0 to 1 over this many steps. A training aid against
            the encoder collapsing onto the prior early on (0: the plain ELBO throughout).
        action_metric_weight: weight of the action-metric term (ours, not the dissertation's;
            0: off, the plain ELBO): see :class:`robossl_ssm.action_metric.ActionMetric`.
            It asks the filtered latents to lie as far apart as the controls between them say,
            so that eq. 3.28's distance to the goal orders the distance the arm must travel.
        action_metric_offsets: the term compares frames up to this many steps apart.
    """

    def __init__(
        self,
        action_dim: PositiveInt = 1,
        dim_a: PositiveInt = 2,
        dim_z: PositiveInt = 3,
        num_bases: PositiveInt = 15,
        hidden_size: PositiveInt = 128,
        lr: PositiveFloat = 3e-4,
        window: PositiveInt = 16,
        heteroscedastic: bool = True,
        transition_noise: PositiveFloat = 0.08,
        emission_noise: PositiveFloat = 1.0,
        initial_cov: PositiveFloat = 20.0,
        image_channels: PositiveInt = 1,
        likelihood: Literal["bernoulli", "gaussian"] = "bernoulli",
        rnn_grad_clip: PositiveFloat | None = None,
        weight_norm: bool = False,
        kl_warmup_steps: NonNegativeInt = 0,
        action_metric_weight: NonNegativeFloat = 0.0,
        action_metric_offsets: PositiveInt = 3,
    ):
        super().__init__()
        self.save_hyperparameters()
        self.encoder = ImageEncoder(dim_a, image_channels, weight_norm)
        self.decoder = ImageDecoder(dim_a, image_channels, weight_norm)
        self.dynamics = MatrixMixture(
            dim_z, action_dim, dim_a, num_bases, hidden_size, weight_norm=weight_norm
        )
        self.register_buffer("reference_error", torch.tensor(float("nan")))
        if action_metric_weight > 0:  # absent otherwise: checkpoints without the term still load
            self.action_metric = ActionMetric()

    # ----------------------------------------------------------------- model pieces
    @property
    def weightings(self) -> tuple[str, ...]:
        """Both weightings once ``Lbar_train`` is measured; before, only the homoscedastic."""
        if self._calibrated():
            return ("heteroscedastic", "homoscedastic")
        return ("homoscedastic",)

    def _calibrated(self) -> bool:
        ref = self.reference_error
        return bool(torch.isfinite(ref)) and bool(ref > 0)

    def process_noise(self, like: Tensor) -> Tensor:
        """Q, ``(n, n)``."""
        return self.hparams.transition_noise * torch.eye(self.dim_z).to(like)

    def reconstruct(self, a: Tensor) -> Tensor:
        """Mean image ``x_hat(a)`` in [0, 1] for measurements ``(..., l)``."""
        return torch.sigmoid(self.decoder(a))

    def reconstruction_error(self, images: Tensor, a: Tensor) -> Tensor:
        """``L_t = ||x_t - x_hat(a_t)||_F^2`` per frame, ``(N, T)`` (eq. 3.20)."""
        return (images - self.reconstruct(a)).pow(2).flatten(2).sum(-1)

    def weights(self, error: Tensor) -> Tensor:
        """Eq. 3.20: ``alpha_t = log(1 + Lbar_train / L_t)``.

        Raises:
            ConfigError: if ``Lbar_train`` was never measured (model not fitted).
        """
        if not self._calibrated():
            raise ConfigError(
                "StructuredSSM: the training reconstruction error Lbar (eq. 3.20) is not set "
                "(robossl's runner measures it with `after_fit` when training ends; a run stopped "
                "before that, or a model trained outside the runner, lacks it); fit the model "
                "through robossl, or call model.calibrate(train_loader), or set "
                "model.heteroscedastic=false"
            )
        return torch.log1p(self.reference_error / error.clamp_min(1e-6)).clamp_min(1e-6)

    def measurement_noise(self, alpha: Tensor) -> Tensor:
        """``R_t = R / alpha_t`` (precision scaled by alpha, eq. 3.19), ``(N, T, l, l)``."""
        eye = torch.eye(self.hparams.dim_a).to(alpha)
        return self.hparams.emission_noise * eye / alpha[..., None, None]

    # ----------------------------------------------------------------- filtering
    def _update(self, a_t, C, R_t, observed_t, mean, cov) -> tuple[Tensor, Tensor, Tensor]:
        """One measurement update through :func:`filter_smooth` on a length-1 window."""
        N, n = mean.shape
        eye = torch.eye(n).to(mean).expand(N, 1, n, n)
        u0 = mean.new_zeros(N, 1, self.hparams.action_dim)
        B0 = mean.new_zeros(N, 1, n, self.hparams.action_dim)
        res = filter_smooth(
            a_t[:, None],
            u0,
            eye,
            B0,
            C[:, None],
            self.process_noise(mean),
            R_t[:, None],
            mean,
            cov,
            mask=observed_t[:, None],
        )
        return res.filtered_mean[:, 0], res.filtered_cov[:, 0], res.log_likelihood

    def _predict(self, step: LocalMatrices, mean, cov, u) -> tuple[Tensor, Tensor]:
        mean = matvec(step.A, mean) + matvec(step.B, u)
        cov = step.A @ cov @ step.A.transpose(-1, -2) + self.process_noise(mean)
        return mean, 0.5 * (cov + cov.transpose(-1, -2))

    def _filter(self, a: Tensor, u: Tensor, R: Tensor, observed: Tensor) -> dict:
        """Causal pass: the GRU reads each *filtered* state to produce the next matrices.

        ``u`` may hold ``T`` controls (then ``A[:, T-1], B[:, T-1]`` are produced too, for
        rollouts) or ``T-1`` (the last control is still to be chosen, as in MPC).
        """
        N, T, _ = a.shape
        n = self.dim_z
        mean = a.new_zeros(N, n)
        cov = (self.hparams.initial_cov * torch.eye(n).to(a)).expand(N, n, n)
        step = self.dynamics.initial(N, a)
        As, Bs, Cs, means, loglik = [], [], [], [], a.new_zeros(N)
        for t in range(T):
            if t > 0:
                step = self.dynamics(mean, u[:, t - 1], step.hidden)
                As.append(step.A)
                Bs.append(step.B)
                mean, cov = self._predict(step, mean, cov, u[:, t - 1])
            Cs.append(step.C)
            mean, cov, ll = self._update(a[:, t], step.C, R[:, t], observed[:, t], mean, cov)
            means.append(mean)
            loglik = loglik + ll
        belief = Belief(mean, cov, step.hidden)
        if u.shape[1] >= T:
            last = self.dynamics(mean, u[:, T - 1], step.hidden)
            As.append(last.A)
            Bs.append(last.B)
        else:  # placeholders, unused by the smoother (A[:, T-1] only matters for rollouts)
            As.append(torch.eye(n).to(a).expand(N, n, n))
            Bs.append(a.new_zeros(N, n, self.hparams.action_dim))
        stack = lambda xs: torch.stack(xs, 1)  # noqa: E731
        return {
            "A": stack(As),
            "B": stack(Bs),
            "C": stack(Cs),
            "means": stack(means),
            "loglik": loglik,
            "belief": belief,
        }

    def _measure(self, images: Tensor, heteroscedastic: bool | None):
        """Encoder means, reconstruction errors, weights and noise for a batch of frames."""
        check_image_batch(images)
        clean, observed = sanitize_frames(images)
        a = self.encoder(clean).mean
        error = self.reconstruction_error(clean, a)
        use = self.hparams.heteroscedastic if heteroscedastic is None else heteroscedastic
        alpha = self.weights(error) if use else torch.ones_like(error)
        return a, error, alpha, self.measurement_noise(alpha), observed

    @torch.no_grad()
    def infer(
        self, images: Tensor, actions: Tensor, heteroscedastic: bool | None = None
    ) -> StructuredInference:
        """Filter and smooth a batch of sequences (measurements are the encoder means).

        Args:
            images: ``(N, T, C, 64, 64)``; frames with NaN pixels are treated as missing.
            actions: ``(N, T, m)`` or ``(N, T-1, m)`` (``action[t]`` follows frame ``t``).
            heteroscedastic: override ``model.heteroscedastic`` for this call.
        """
        self._check_actions(images, actions, allow_one_less=True)
        a, error, alpha, R, observed = self._measure(images, heteroscedastic)
        out = self._filter(a, actions, R, observed)
        u = actions if actions.shape[1] == a.shape[1] else F.pad(actions, (0, 0, 0, 1))
        mean0 = a.new_zeros(a.shape[0], self.dim_z)
        P0 = self.hparams.initial_cov * torch.eye(self.dim_z).to(a)
        Q = self.process_noise(a)
        res = filter_smooth(a, u, out["A"], out["B"], out["C"], Q, R, mean0, P0, mask=observed)
        return StructuredInference(
            a, R, alpha, error, observed, out["A"], out["B"], out["C"], res, out["belief"]
        )

    def latents(self, batch: dict, weighting: Weighting | None = None) -> Tensor:
        """Smoothed latent means ``(N, T, n)`` of a batch (Fig. 3.3)."""
        flag = self._flag(weighting)
        return self.infer(batch["image"], batch["action"], flag).result.smoothed_mean

    def _flag(self, weighting: str | None) -> bool | None:
        """The ``heteroscedastic`` flag of :meth:`infer` for a weighting name (None: as set)."""
        self.check_weighting(weighting)
        return None if weighting is None else WEIGHTINGS[weighting]

    # ----------------------------------------------------------------- prediction / control
    @torch.no_grad()
    def predict(
        self,
        batch: dict,
        num_condition: int,
        horizon: int,
        weighting: Weighting | None = None,
        images: Tensor | None = None,
    ) -> LatentRollout:
        """Condition on ``k`` frames, roll the dynamics with the recorded controls, decode.

        Section 3.9.1: the first ``k`` frames are filtered; then ``z_{t+1} = A_t z_t + B_t u_t``
        with matrices from the GRU along the predicted means, ``a_t = C_t z_t``, and the decoder
        renders ``x_hat_t``.

        Args:
            batch: dict with ``"image"`` ``(N, T, C, 64, 64)`` and ``"action"`` ``(N, T, m)``.
            num_condition: k frames to condition on.
            horizon: H frames to predict (needs ``k + H <= T``).
            weighting: ``heteroscedastic`` / ``homoscedastic`` to override
                ``model.heteroscedastic`` (None: as configured).
            images: optional conditioning frames replacing ``batch["image"][:, :k]`` (e.g.
                corrupted copies).
        """
        actions = batch["action"]
        cond = batch["image"][:, :num_condition] if images is None else images[:, :num_condition]
        _check_horizon(num_condition, horizon, actions.shape[1])
        inf = self.infer(cond, actions[:, :num_condition], self._flag(weighting))
        z = inf.result.filtered_mean[:, -1]
        step = self.dynamics(z, actions[:, num_condition - 1], inf.belief.hidden)
        zs, as_ = [], []
        for j in range(horizon):
            t = num_condition - 1 + j
            z = matvec(step.A, z) + matvec(step.B, actions[:, t])
            zs.append(z)
            as_.append(matvec(step.C, z))
            if t + 1 < actions.shape[1]:
                step = self.dynamics(z, actions[:, t + 1], step.hidden)
        predicted, a_pred = torch.stack(zs, 1), torch.stack(as_, 1)
        return LatentRollout(self.reconstruct(a_pred), inf.result.filtered_mean, predicted)

    @torch.no_grad()
    def frame_weights(self, images: Tensor) -> Tensor:
        """The eq. 3.20 weights ``alpha (N, T)`` of frames ``(N, T, C, 64, 64)``, whatever the
        configured weighting (for diagnostics: what the heteroscedastic filter would do)."""
        return self._measure(images, True)[2]

    # ----------------------------------------------------------------- training
    def elbo(self, images: Tensor, actions: Tensor) -> dict[str, Tensor]:
        """Per-sequence terms of eq. 3.17 for one sample ``a ~ q(a | x)``.

        Returns:
            dict of ``(N,)`` tensors: ``elbo``, ``reconstruction`` (log p(x|a)), ``entropy``
            (-log q(a|x)) and ``lgssm`` (log p(a|u) from the filter); with the action-metric
            term on, ``action_metric`` too (its summed squared error, not part of ``elbo``).
        """
        self._check_actions(images, actions)
        check_image_batch(images)
        clean, observed = sanitize_frames(images)
        q = self.encoder(clean)
        a = q.rsample()
        R = self.measurement_noise(torch.ones(a.shape[:2]).to(a))
        filtered = self._filter(a, actions, R, observed)
        lgssm = filtered["loglik"]
        w = observed.to(a.dtype)
        recon = (self._log_likelihood(clean, a) * w).sum(1)
        entropy = -(Gaussian(q.mean, q.logvar).log_prob(a) * w).sum(1)
        terms = {
            "elbo": recon + entropy + lgssm,
            "reconstruction": recon,
            "entropy": entropy,
            "lgssm": lgssm,
        }
        if self.hparams.action_metric_weight > 0:
            terms["action_metric"] = self.action_metric(
                filtered["means"], actions, observed, self.hparams.action_metric_offsets
            )
        return terms

    def _log_likelihood(self, images: Tensor, a: Tensor) -> Tensor:
        """``log p(x_t | a_t)`` per frame, ``(N, T)``."""
        logits = self.decoder(a)
        if self.hparams.likelihood == "bernoulli":
            ll = -F.binary_cross_entropy_with_logits(logits, images, reduction="none")
        else:
            ll = -0.5 * (torch.sigmoid(logits) - images).pow(2) - 0.5 * math.log(2 * math.pi)
        return ll.flatten(2).sum(-1)

    def _step(self, batch: dict, stage: str, random_crop: bool) -> Tensor:
        images, actions = batch["image"], batch["action"]
        self._check_actions(images, actions)
        images, actions = _crop(images, actions, self.hparams.window, random_crop)
        terms = self.elbo(images, actions)
        T = images.shape[1]
        beta = self._beta() if stage == "train" else 1.0
        objective = terms["reconstruction"] + beta * (terms["entropy"] + terms["lgssm"])
        if "action_metric" in terms:
            objective = objective - self.hparams.action_metric_weight * terms["action_metric"]
        loss = -objective.mean() / T
        bs = images.shape[0]
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=bs)
        for k in ("reconstruction", "entropy", "lgssm", "action_metric"):
            if k in terms:
                self.log(f"{stage}/{k}", terms[k].mean() / T, batch_size=bs)
        return loss

    def _beta(self) -> float:
        warmup = self.hparams.kl_warmup_steps
        beta = min(1.0, self.global_step / warmup) if warmup else 1.0
        self.log("train/beta", beta)
        return beta

    def training_step(self, batch: dict, batch_idx: int) -> Tensor:
        """Negative ELBO per frame on a random window of each sequence."""
        return self._step(batch, "train", random_crop=True)

    def validation_step(self, batch: dict, batch_idx: int) -> Tensor:
        """Negative ELBO per frame on the first window of each sequence."""
        return self._step(batch, "val", random_crop=False)

    def after_fit(self, datamodule) -> None:
        """Measure ``Lbar_train`` (eq. 3.20) over the whole training set with these weights.

        robossl's after-fit hook (:mod:`robossl.after_fit`): the runner calls it once training
        ends, on the weights of each checkpoint it kept, and saves the value with them.
        """
        value = self.calibrate(datamodule.train_dataloader())
        log.info("Lbar_train = %.4g (eq. 3.20) over the training set", value)

    @torch.no_grad()
    def calibrate(self, loader) -> float:
        """Set ``reference_error`` to the mean reconstruction error over every frame that
        ``loader`` yields (eq. 3.20: the training loader, all of it)."""
        was_training = self.training
        self.eval()
        total, count = 0.0, 0
        for batch in loader:
            clean, observed = sanitize_frames(batch["image"].to(self.device))
            error = self.reconstruction_error(clean, self.encoder(clean).mean)
            total += float(error[observed].sum())
            count += int(observed.sum())
        self.train(was_training)
        if count == 0:
            raise ConfigError("StructuredSSM.calibrate: the loader yielded no usable frames")
        self.reference_error.fill_(total / count)
        return total / count

    def on_before_optimizer_step(self, optimizer) -> None:
        """Clip the GRU's gradient norm only (section 3.8), when configured."""
        if self.hparams.rnn_grad_clip:
            torch.nn.utils.clip_grad_norm_(self.dynamics.parameters(), self.hparams.rnn_grad_clip)

    def configure_optimizers(self):
        """Adam with the dissertation's learning rate."""
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr)

    def _check_actions(self, images: Tensor, actions: Tensor, allow_one_less=False) -> None:
        m = self.hparams.action_dim
        if actions.dim() != 3 or actions.shape[-1] != m:
            raise ConfigError(
                f"model.action_dim={m} but batch['action'] has shape {tuple(actions.shape)}; "
                f"set model.action_dim to the dataset's action size"
            )
        T, Ta = images.shape[1], actions.shape[1]
        if actions.shape[0] != images.shape[0] or not (Ta == T or (allow_one_less and Ta == T - 1)):
            raise ConfigError(
                f"batch['image'] {tuple(images.shape[:2])} and batch['action'] "
                f"{tuple(actions.shape[:2])} must agree in batch size and sequence length"
            )


def _crop(images: Tensor, actions: Tensor, window: int, random_crop: bool):
    T = images.shape[1]
    if window >= T:
        return images, actions
    start = int(torch.randint(0, T - window + 1, ())) if random_crop else 0
    return images[:, start : start + window], actions[:, start : start + window]


def _check_horizon(num_condition: int, horizon: int, length: int) -> None:
    if num_condition < 1 or horizon < 1 or num_condition + horizon > length:
        raise ConfigError(
            f"num_condition={num_condition} + horizon={horizon} must be >= 2 and fit the "
            f"sequence length {length}; lower them or use longer sequences"
        )
