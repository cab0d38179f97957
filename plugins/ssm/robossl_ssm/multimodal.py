"""The multimodal sequential latent variable model (section 3.6).

Each modality has its own Gaussian expert ``q~(z_t | x_t^n)``; the posterior at every step is
their product with the transition prior ``p(z_t | z_{t-1}, u_{t-1})`` (eq. 3.27), so the model
filters: at each step it decides, through the experts' variances, how much to trust each sensor
and how much the dynamics. The transition is a GRU mixing K linear base matrices with a learned
state-dependent variance (section 3.8: single-layer GRU, 256 units, diagonal 16-D Gaussians).

Modality sets (section 3.10): ``V`` image only; ``VP`` image + proprioception; ``VH`` image +
force-torque; ``VHP`` image + both, the two windows joined into one second modality of 12
channels as the dissertation does; ``VHP-C`` the concatenation baseline: one expert on the
concatenated image and window features instead of a product of per-modality experts.

Training maximises eq. 3.23 with the factorisation of eq. 3.27: reconstruction of every used
modality from a posterior sample, minus the per-step KL between posterior and transition prior.
"""

from __future__ import annotations

import math
from typing import Literal

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from robossl.errors import ConfigError
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt
from robossl_ssm.experts import gaussian_kl, product_of_experts
from robossl_ssm.latent import LatentSSM, Weighting
from robossl_ssm.lgssm import matvec
from robossl_ssm.networks import (
    Gaussian,
    GaussianHead,
    ImageDecoder,
    ImageEncoder,
    ImageTrunk,
    LatentRollout,
    MatrixMixture,
    WindowDecoder,
    WindowEncoder,
    WindowTrunk,
    check_image_batch,
    sanitize_frames,
)

__all__ = ["MODALITY_SETS", "MultimodalSSM"]

#: Sensor windows each modality set uses besides the image, and whether it concatenates.
MODALITY_SETS: dict[str, tuple[tuple[str, ...], bool]] = {
    "V": ((), False),
    "VP": (("proprio",), False),
    "VH": (("force_torque",), False),
    "VHP": (("proprio", "force_torque"), False),
    "VHP-C": (("proprio", "force_torque"), True),
}
ModalitySet = Literal["V", "VP", "VH", "VHP", "VHP-C"]


class MultimodalSSM(L.LightningModule, LatentSSM):
    """Product-of-experts latent SSM over images, proprioception and force-torque.

    Args:
        modalities: one of ``V``, ``VP``, ``VH``, ``VHP``, ``VHP-C``.
        action_dim: control size m (2 for planar pushing).
        dim_z: latent size (16).
        num_bases: K linear base transitions mixed by the GRU.
        hidden_size: GRU units (256).
        lr: Adam learning rate (3e-4).
        rnn_grad_clip: gradient-norm clip of the transition network (0.5; None: off).
        weight_norm: weight normalisation on every layer except the GRU (section 3.8).
        transition_weight_norm: with ``weight_norm``, also normalise the transition's mixing
            layer and log-variance head (section 3.8: every layer but the GRU); false
            rebuilds checkpoints saved before these two were normalised.
        window_length: sensor samples per image frame (32 synthetic, 10 MIT).
        proprio_channels: channels of the proprioception window (6 synthetic: tip position
            and velocity; 2 MIT: tip position).
        force_torque_channels: channels of the force-torque window (6 synthetic; 3 MIT:
            in-plane force and the torque about the vertical).
        proprio_scale: factor applied to proprioception before encoding.
        force_torque_scale: factor applied to force-torque (1/100, REFERENCE.md).
        initial_var: variance of ``p(z_1) = N(0, initial_var I)``, the "arbitrary initial
            distribution with high uncertainty" of section 3.3 (20, as the authors' code).
        image_channels: 1 for grayscale.
        kl_weight: weight of the KL term (1 = the ELBO).
        kl_warmup_steps: ramp the KL weight linearly from 0 to ``kl_weight`` over this many
            training steps (0: off), against early posterior collapse.
    """

    def __init__(
        self,
        modalities: ModalitySet = "VHP",
        action_dim: PositiveInt = 2,
        dim_z: PositiveInt = 16,
        num_bases: PositiveInt = 15,
        hidden_size: PositiveInt = 256,
        lr: PositiveFloat = 3e-4,
        rnn_grad_clip: PositiveFloat | None = 0.5,
        weight_norm: bool = True,
        transition_weight_norm: bool = True,
        window_length: PositiveInt = 32,
        proprio_channels: PositiveInt = 6,
        force_torque_channels: PositiveInt = 6,
        proprio_scale: PositiveFloat = 1.0,
        force_torque_scale: PositiveFloat = 0.01,
        initial_var: PositiveFloat = 20.0,
        image_channels: PositiveInt = 1,
        kl_weight: NonNegativeFloat = 1.0,
        kl_warmup_steps: NonNegativeInt = 0,
    ):
        super().__init__()
        self.save_hyperparameters()
        self.windows, self.concatenate = MODALITY_SETS[modalities]
        self.channels = {"proprio": proprio_channels, "force_torque": force_torque_channels}
        wn, ch = weight_norm, sum(self.channels[k] for k in self.windows)
        if self.concatenate:
            self.image_trunk = ImageTrunk(image_channels, wn)
            self.window_trunk = WindowTrunk(ch, window_length, wn)
            features = ImageTrunk.out_features + self.window_trunk.out_features
            self.joint_head = GaussianHead(features, dim_z, wn)
        else:
            self.image_expert = ImageEncoder(dim_z, image_channels, wn)
            if self.windows:
                self.window_expert = WindowEncoder(ch, dim_z, window_length, wn)
        self.image_decoder = ImageDecoder(dim_z, image_channels, wn)
        if self.windows:
            self.window_decoder = WindowDecoder(dim_z, ch, window_length, wn)
            self.window_logvar = nn.Parameter(torch.zeros(ch))
        self.dynamics = MatrixMixture(
            dim_z,
            action_dim,
            None,
            num_bases,
            hidden_size,
            learn_variance=True,
            weight_norm=wn and transition_weight_norm,
        )

    # ----------------------------------------------------------------- interface
    @property
    def weightings(self) -> tuple[str, ...]:
        """None: the experts' own variances weight each modality (eq. 3.27)."""
        return ()

    # ----------------------------------------------------------------- inputs
    def _check_batch(self, batch: dict) -> None:
        """Modalities must be present and agree in length and rate (clear errors otherwise)."""
        hp = self.hparams
        images, actions = batch.get("image"), batch.get("action")
        if images is None or actions is None:
            raise ConfigError("the batch needs 'image' and 'action' entries for model.ssm")
        check_image_batch(images)
        N, T = images.shape[:2]
        if actions.dim() != 3 or actions.shape[-1] != hp.action_dim:
            raise ConfigError(
                f"model.action_dim={hp.action_dim} but batch['action'] has shape "
                f"{tuple(actions.shape)}; set model.action_dim to the dataset's action size"
            )
        lengths = {"image": (N, T), "action": tuple(actions.shape[:2])}
        for key in self.windows:
            if key not in batch:
                raise ConfigError(
                    f"model.modalities={hp.modalities} needs batch['{key}'], which the dataset "
                    f"does not provide (keys: {sorted(batch)}); use a pushing dataset or "
                    f"model.modalities=V"
                )
            w, channels = batch[key], self.channels[key]
            lengths[key] = tuple(w.shape[:2])
            if w.dim() != 4 or w.shape[2] != hp.window_length or w.shape[3] != channels:
                raise ConfigError(
                    f"batch['{key}'] must be (N, T, window_length={hp.window_length}, "
                    f"{key}_channels={channels}), got {tuple(w.shape)}: its rate per image "
                    f"frame or its channels do not match model.window_length / "
                    f"model.{key}_channels"
                )
        if len(set(lengths.values())) > 1:
            raise ConfigError(
                f"modalities disagree in (batch, time) length: {lengths}; every modality "
                f"needs one entry per image frame"
            )

    def _window(self, batch: dict) -> tuple[Tensor, Tensor]:
        """The (scaled) second modality ``(N, T, L, C)`` and its observed-mask ``(N, T)``."""
        scale = {
            "proprio": self.hparams.proprio_scale,
            "force_torque": self.hparams.force_torque_scale,
        }
        w = torch.cat([batch[k] * scale[k] for k in self.windows], -1)
        observed = torch.isfinite(w).flatten(2).all(-1)
        return torch.where(torch.isfinite(w), w, torch.zeros((), dtype=w.dtype)), observed

    def experts(self, batch: dict) -> tuple[list[Gaussian], Tensor, dict[str, Tensor]]:
        """Per-modality Gaussian experts ``(N, T, n)`` and their mask ``(E, N, T)``.

        Also returns the cleaned observations and their masks for the likelihood terms.
        """
        images, img_obs = sanitize_frames(batch["image"])
        data = {"image": images, "image_mask": img_obs}
        if self.windows:
            window, win_obs = self._window(batch)
            data.update(window=window, window_mask=win_obs)
        if self.concatenate:
            N, T = images.shape[:2]
            f_img = self.image_trunk(images.reshape(-1, *images.shape[2:]))
            f_win = self.window_trunk(window.reshape(-1, *window.shape[2:]))
            g = self.joint_head(torch.cat([f_img, f_win], -1))
            expert = Gaussian(g.mean.reshape(N, T, -1), g.logvar.reshape(N, T, -1))
            return [expert], (img_obs | win_obs)[None], data
        experts, masks = [self.image_expert(images)], [img_obs]
        if self.windows:
            experts.append(self.window_expert(window))
            masks.append(win_obs)
        return experts, torch.stack(masks), data

    # ----------------------------------------------------------------- filtering
    def _filter(self, experts, mask, actions, sample: bool) -> dict:
        """Eq. 3.27 step by step: prior from the transition, product with the experts."""
        N, T, n = experts[0].mean.shape
        like = experts[0].mean
        # p(z_1) = N(0, initial_var I): vague, so the first frame's experts place z_1
        logvar_1 = like.new_full((N, n), math.log(self.hparams.initial_var))
        prior = Gaussian(like.new_zeros(N, n), logvar_1)
        hidden = self.dynamics.initial_hidden(N, like)
        keep_prior = torch.ones_like(mask[:1, :, 0])
        posts, kls, zs = [], [], []
        z = None
        for t in range(T):
            if t > 0:
                step = self.dynamics(z, actions[:, t - 1], hidden)
                hidden = step.hidden
                mean = matvec(step.A, z) + matvec(step.B, actions[:, t - 1])
                prior = Gaussian(mean, step.logvar)
            step_experts = [Gaussian(e.mean[:, t], e.logvar[:, t]) for e in experts]
            post = product_of_experts(
                [prior, *step_experts], torch.cat([keep_prior, mask[:, :, t]])
            )
            z = post.rsample() if sample else post.mean
            posts.append(post)
            kls.append(gaussian_kl(post, prior))
            zs.append(z)
        return {
            "z": torch.stack(zs, 1),
            "mean": torch.stack([p.mean for p in posts], 1),
            "kl": torch.stack(kls, 1),
            "hidden": hidden,
        }

    @torch.no_grad()
    def latents(self, batch: dict, weighting: Weighting | None = None) -> Tensor:
        """Filtered posterior means ``(N, T, n)`` (the multimodal model filters, eq. 3.27)."""
        self.check_weighting(weighting)
        self._check_batch(batch)
        experts, mask, _ = self.experts(batch)
        return self._filter(experts, mask, batch["action"], sample=False)["mean"]

    @torch.no_grad()
    def predict(
        self,
        batch: dict,
        num_condition: int,
        horizon: int,
        weighting: Weighting | None = None,
        images: Tensor | None = None,
    ) -> LatentRollout:
        """Filter ``k`` steps with every modality, roll the transition means, decode images.

        ``weighting`` must be None: this model offers no choice (:attr:`weightings`).
        """
        self.check_weighting(weighting)
        self._check_batch(batch)
        actions = batch["action"]
        k, T = num_condition, actions.shape[1]
        if k < 1 or horizon < 1 or k + horizon > T:
            raise ConfigError(
                f"num_condition={k} + horizon={horizon} must fit the sequence length {T}"
            )
        cond = {key: v[:, :k] for key, v in batch.items() if torch.is_tensor(v) and v.dim() > 2}
        if images is not None:
            cond["image"] = images[:, :k]
        experts, mask, _ = self.experts(cond)
        out = self._filter(experts, mask, actions[:, :k], sample=False)
        z, hidden, zs = out["mean"][:, -1], out["hidden"], []
        for j in range(horizon):
            t = k - 1 + j
            step = self.dynamics(z, actions[:, t], hidden)
            z, hidden = matvec(step.A, z) + matvec(step.B, actions[:, t]), step.hidden
            zs.append(z)
        predicted = torch.stack(zs, 1)
        return LatentRollout(torch.sigmoid(self.image_decoder(predicted)), out["mean"], predicted)

    # ----------------------------------------------------------------- training
    def elbo(self, batch: dict, kl_weight: float | None = None) -> dict[str, Tensor]:
        """Per-sequence terms of eq. 3.23 ``(N,)``: reconstruction per modality and KL."""
        self._check_batch(batch)
        experts, mask, data = self.experts(batch)
        out = self._filter(experts, mask, batch["action"], sample=True)
        z = out["z"]
        logits = self.image_decoder(z)
        img_ll = -F.binary_cross_entropy_with_logits(logits, data["image"], reduction="none")
        terms = {"image": (img_ll.flatten(2).sum(-1) * data["image_mask"]).sum(1)}
        if self.windows:
            lv = self.window_logvar.clamp(-10.0, 5.0)
            err = (self.window_decoder(z) - data["window"]).pow(2)
            ll = -0.5 * (err * torch.exp(-lv) + lv + math.log(2 * math.pi))
            terms["window"] = (ll.flatten(2).sum(-1) * data["window_mask"]).sum(1)
        terms["kl"] = out["kl"].sum(1)
        recon = sum(v for k, v in terms.items() if k != "kl")
        weight = self.hparams.kl_weight if kl_weight is None else kl_weight
        terms["elbo"] = recon - weight * terms["kl"]
        return terms

    def _step(self, batch: dict, stage: str) -> Tensor:
        weight = self.hparams.kl_weight
        warmup = self.hparams.kl_warmup_steps
        if stage == "train" and warmup:
            weight *= min(1.0, self.global_step / warmup)
            self.log("train/kl_weight", weight)
        terms = self.elbo(batch, weight)
        N, T = batch["image"].shape[:2]
        loss = -terms["elbo"].mean() / T
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=N)
        for key, value in terms.items():
            if key != "elbo":
                self.log(f"{stage}/{key}", value.mean() / T, batch_size=N)
        return loss

    def training_step(self, batch: dict, batch_idx: int) -> Tensor:
        """Negative ELBO per frame."""
        return self._step(batch, "train")

    def validation_step(self, batch: dict, batch_idx: int) -> Tensor:
        """Negative ELBO per frame on held-out sequences."""
        return self._step(batch, "val")

    def on_before_optimizer_step(self, optimizer) -> None:
        """Clip the GRU's gradient norm (0.5 in section 3.8)."""
        if self.hparams.rnn_grad_clip:
            torch.nn.utils.clip_grad_norm_(self.dynamics.parameters(), self.hparams.rnn_grad_clip)

    def configure_optimizers(self):
        """Adam, lr 3e-4 (section 3.8)."""
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr)
