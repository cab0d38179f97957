"""The GGIK conditional VAE (dissertation section 4.4) as a LightningModule.

Three GNNs of one backbone family (``egnn`` by default, section 4.5):

- ``GNN_enc`` sees the full graph ``G`` (all points, all distances);
- ``GNN_prior`` sees the partial graph ``G~`` (anchor points only, known distances only);
- ``GNN_dec`` sees the partial graph again, with the latent ``Z`` in its node features, and
  moves the partial point set to the full one through its equivariant coordinate updates.

Posterior ``q(z_i | G) = N(mu_i, diag sigma_i^2)`` (Eq. 4.8); its head reads the full- and
partial-graph embeddings of each node (the partial graph is part of ``G``). Prior
``p(z_i | G~) = sum_k pi_ki N(mu_ki, diag sigma_ki^2)`` with ``K = 16`` (Eq. 4.6). Likelihood
``N(p_i | mu_i, sigma_eps I)`` with a fixed small ``sigma_eps`` (Eq. 4.5), which makes the
reconstruction term a weighted squared error. The loss is ``rec_gain * |e|^2 + beta * KL`` in
metres and nats, so ``sigma_eps = sqrt(beta / (2 rec_gain))``. With beta = 1 the likelihood is
22 cm wide: an informative latent does not pay, the posterior collapses onto the prior and
the samples for one goal are all alike. The default beta = 1e-3 (sigma_eps = 7 mm) keeps
them diverse but leaves the prior far from the posterior (prior samples decode 4x worse
than the posterior mean). Measured at equal compute, a warm-up from 1e-3 to beta = 1
samples best: 0.6x the error of beta = 1e-3 and 19x the distinct solutions of beta = 1 from
the start; the paper experiments train that way (plugins/ggik/docs/training.md).

The KL between a Gaussian and a mixture has no closed form, so it is a Monte Carlo estimate
over ``kl_samples`` posterior draws (the authors' code uses 128). Only the distribution
heads' log-densities are evaluated per draw, and the mixture's as one batched matmul per
node (:meth:`MixturePrior.log_prob`), so 128 draws cost 6 % more time than 16 per training
step (``plugins/ggik/benchmarks/training.py --kl-samples``). ``beta_start`` and
``beta_warmup_steps`` ramp beta log-linearly from a small value up to ``beta`` (a KL warm-up),
so a run can end at beta = 1, the true ELBO, without collapsing the posterior at the start.

Validation reports what inference uses: ``val/prior_point_err`` is the mean point error of
a decoded *prior* sample (Algorithm 1 samples the prior), ``val/posterior_point_err`` that
of the posterior mean; their gap says how far the prior is from the posterior. Select
checkpoints by the first (``monitor=val/prior_point_err``), not by the loss.

Architecture keys beyond the dissertation's defaults (each reproduces the models trained
before it when absent, so old checkpoints and the shipped weights load unchanged):

- ``mlp_hidden``: hidden width of the EGNN MLPs and the distribution heads, with ``hidden``
  the node and message width. The authors' ``train.sh`` is ``hidden=64, mlp_hidden=128``
  (the paper experiments'); None: ``hidden`` throughout.
- ``node_types``: ``dissertation`` types nodes as section 4.3.3 (base / joint or link / end
  effector, the graph's ``node_type``); ``authors`` as their release (x and y "base", the rest
  "robot"), which every model before this key was trained on.
- ``output``: the decoder mean. ``egnn`` is the final EGNN coordinates. Unknown nodes start
  on p0 and each layer moves them by a mean of ``phi_x``-weighted relative vectors whose
  weights start near zero (``coord_gain``), so large weights must be learnt before a node
  moves far. ``anchors`` adds, per node, a learnt combination of the five anchor vectors
  ``x, y, q0, pn, qn`` relative to p0 (coefficients from the node's final features, a
  normally initialised head): equivariant, since the anchors move with the problem, and
  able to place a node anywhere from the first step. Measured at equal compute it lowers
  the prior-sample error by using the latent less (half the KL, less than half the
  distinct solutions) and fits the loss no faster, so the paper experiments keep ``egnn``
  (plugins/ggik/docs/training.md, "Decoder output at equal compute").

The training batch is a mapping of dense tensors named as the fields of
``robossl_ggik.graph.DistanceGraph`` (see :func:`robossl_ggik.graph.graph_batch`).

``pretrained`` starts the networks from a shipped model (``robossl_ggik/weights/``), so
``robossl experiment=ggik/shipped`` finds its weights in any install, wheel included.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal

import lightning as L
import torch

from robossl.errors import ConfigError
from robossl.validation import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    validated,
)
from robossl_ggik import chunking
from robossl_ggik.authors_layout import BranchedHead, LiftedEGNN
from robossl_ggik.backbones import Backbone, build_backbone, matched_hidden
from robossl_ggik.checkpoints import Shipped, read_shipped
from robossl_ggik.egnn import mlp
from robossl_ggik.graph import authors_node_type

_LOG_2PI = math.log(2.0 * math.pi)
#: Hyperparameters that fix the shapes of the weights or what they compute (a pretrained
#: model must match them; a key missing from a checkpoint has its default).
ARCHITECTURE = (
    "backbone",
    "hidden",
    "mlp_hidden",
    "num_layers",
    "latent_dim",
    "num_components",
    "node_types",
    "output",
    "layout",
)
#: Node classes the networks read: section 4.3.3's or the authors' release's (see module doc).
NodeTypes = Literal["authors", "dissertation"]
#: The decoder's mean: the final EGNN coordinates, or those plus anchor-vector combinations.
Output = Literal["egnn", "anchors"]
#: The networks around the EGNN layers: ours (equivariant) or the authors' release's.
Layout = Literal["ours", "authors"]
#: Anchor nodes of every graph: p0, x, y, q0, pn, qn (``graph.py``).
NUM_ANCHORS = 6


def warmup_beta(step: int, beta: float, start: float | None, steps: int) -> float:
    """KL weight at optimiser ``step``: log-linear from ``start`` to ``beta`` over ``steps``."""
    if not steps or start is None or beta == 0:
        return beta
    t = min(1.0, step / steps)
    return math.exp(math.log(start) + t * (math.log(beta) - math.log(start)))


@contextmanager
def full_float32(device_type: str) -> Iterator[None]:
    """Run the enclosed code without autocast and with exact float32 matmuls (no TF32/bf16)."""
    precision = torch.get_float32_matmul_precision()
    torch.set_float32_matmul_precision("highest")
    try:
        with torch.autocast(device_type, enabled=False):
            yield
    finally:
        torch.set_float32_matmul_precision(precision)


@dataclass(frozen=True)
class MixturePrior:
    """Per-node mixture ``p(z_i | G~)``: logits ``(..., K)``, mean/log-std ``(..., K, F)``."""

    logits: torch.Tensor
    mu: torch.Tensor
    log_std: torch.Tensor

    def log_prob(self, z: torch.Tensor) -> torch.Tensor:
        """``log p(z)`` for ``z (*draws, ..., F)``, ``...`` the prior's batch shape.

        Each component's quadratic form is expanded, ``|(z - m) / s|^2 = z^2 . s^-2
        - 2 z . m s^-2 + m^2 . s^-2``, so every draw of a node meets all K components in one
        batched matmul of ``[z^2, z]`` against ``[s^-2, -2 m s^-2]``: the
        ``(*draws, ..., K, F)`` tensor of differences is never formed. With 128 draws that
        tensor was half of a training step. Both sides are first centred on the node's mean
        component mean (an exact shift), so float32 cancellation scales with the spread of
        the latents, not their offset; it still grows as ``1 / s^2`` (within 1e-3 nats of
        float64 for the test's components, widths down to 0.026).

        That cancellation needs at least float32 products, so the density is computed in
        float32 with autocast off and full-precision matmuls even when the rest of a step
        runs in bfloat16 (``trainer.precision=bf16-mixed``) or TF32 (``matmul_precision``):
        a bfloat16 product keeps 8 bits, and the terms cancel by far more.
        """
        batch = self.mu.shape[:-2]
        if z.shape[z.dim() - len(batch) - 1 : -1] != batch:
            raise ValueError(
                f"z {tuple(z.shape)} must end in the prior's batch shape {tuple(batch)} and F; "
                "expand z to it (draws go in front)"
            )
        with full_float32(z.device.type):
            return self._log_prob(z)

    def _log_prob(self, z: torch.Tensor) -> torch.Tensor:
        batch, f = self.mu.shape[:-2], z.shape[-1]
        wide = torch.promote_types(torch.promote_types(z.dtype, self.mu.dtype), torch.float32)
        z, mu, log_std, logits = (t.to(wide) for t in (z, self.mu, self.log_std, self.logits))
        draws = z.shape[: z.dim() - len(batch) - 1]
        nodes = math.prod(batch)
        centre = mu.mean(-2)  # (..., F)
        mu = mu - centre[..., None, :]
        z = (z - centre).expand(*draws, *batch, f).reshape(-1, nodes, f).transpose(0, 1)
        inv_var = torch.exp(-2.0 * log_std)
        weights = torch.cat([inv_var, -2.0 * mu * inv_var], -1).reshape(nodes, -1, 2 * f)
        quad = torch.bmm(torch.cat([z * z, z], -1), weights.transpose(1, 2))  # (nodes, D, K)
        quad = quad.transpose(0, 1).reshape(*draws, *batch, -1)
        offset = (mu * mu * inv_var + 2.0 * log_std).sum(-1) + f * _LOG_2PI  # (..., K)
        comp = -0.5 * (quad + offset)
        return torch.logsumexp(torch.log_softmax(logits, -1) + comp, dim=-1)

    def sample(self, num_samples: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """``(num_samples, ..., F)`` draws: a component per node, then its Gaussian.

        The random numbers are drawn on the generator's device (a CPU generator works for
        a model on a GPU) and moved to the model's.
        """
        dev = generator.device if generator is not None else self.mu.device
        probs = torch.softmax(self.logits, -1)
        flat = probs.reshape(-1, probs.shape[-1]).to(dev)
        k = torch.multinomial(flat, num_samples, replacement=True, generator=generator)
        k = k.T.reshape(num_samples, *probs.shape[:-1]).to(self.mu.device)  # (S, ...)
        idx = k[..., None, None].expand(*k.shape, 1, self.mu.shape[-1])
        mu = torch.gather(self.mu.expand(num_samples, *self.mu.shape), -2, idx).squeeze(-2)
        ls = torch.gather(self.log_std.expand(num_samples, *self.mu.shape), -2, idx).squeeze(-2)
        noise = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=dev)
        return mu + torch.exp(ls) * noise.to(mu.device)


class GGIK(L.LightningModule):
    """Generative graphical inverse kinematics: a CVAE over distance-geometric robot graphs."""

    @validated
    def __init__(
        self,
        backbone: Backbone = "egnn",
        hidden: PositiveInt = 128,
        num_layers: PositiveInt = 5,
        mlp_hidden: PositiveInt | None = None,
        node_types: NodeTypes = "authors",
        output: Output = "egnn",
        layout: Layout = "ours",
        coord_gain: PositiveFloat = 1e-3,
        latent_dim: PositiveInt = 16,
        num_components: PositiveInt = 16,
        beta: NonNegativeFloat = 1e-3,
        beta_start: PositiveFloat | None = None,
        beta_warmup_steps: NonNegativeInt = 0,
        kl_samples: PositiveInt = 1,
        rec_gain: PositiveFloat = 10.0,
        lr: PositiveFloat = 3e-4,
        weight_decay: NonNegativeFloat = 1e-2,
        lr_step_epochs: PositiveInt = 60,
        lr_gamma: PositiveFloat = 0.5,
        match_parameters: bool = True,
        pretrained: Shipped | None = None,
    ):
        """Build the three GNNs and the distribution heads.

        Args:
            backbone: GNN family: ``egnn`` (equivariant, the dissertation's) or one of the
                ablation baselines ``mpnn``, ``gat``, ``gcn``, ``sage`` (section 4.8.6).
            hidden: EGNN node feature and message width (64 in the authors' ``train.sh``).
            num_layers: message-passing layers per GNN (5 in the dissertation).
            mlp_hidden: hidden width of the EGNN MLPs and the distribution heads (128 in the
                dissertation and ``train.sh``; None: ``hidden``, as models before this key).
            node_types: node classes of the input features: ``dissertation`` (section 4.3.3)
                or ``authors`` (their release; what models before this key read).
            output: decoder mean: ``egnn`` (final coordinates) or ``anchors`` (plus a learnt
                combination of the anchor vectors per node).
            layout: ``ours`` (coordinates 3-D throughout, E(3)-equivariant) or ``authors``
                (their release's lifting MLPs, output MLPs and branched heads around the
                same layers; not equivariant; :mod:`~robossl_ggik.authors_layout`).
            coord_gain: init gain of the EGNN coordinate weights ``phi_x`` (1e-3 as the
                reference EGNN: points barely move at first).
            latent_dim: per-node latent size ``F`` (16).
            num_components: Gaussian components of the prior per node ``K`` (16).
            beta: weight of the KL term of the ELBO (Eq. 4.7); it sets the likelihood width
                ``sigma_eps = sqrt(beta / (2 rec_gain))`` (1e-3: 7 mm).
            beta_start: with ``beta_warmup_steps``, the KL weight at step 0, raised
                log-linearly to ``beta`` over the warm-up (None: ``beta`` throughout).
            beta_warmup_steps: optimiser steps of the KL warm-up (0: none).
            kl_samples: posterior draws of the Monte Carlo KL estimate (128 in the authors'
                code; the reconstruction always decodes the first draw).
            rec_gain: reconstruction weight of nodes with unknown positions; nodes whose
                position the partial graph fixes (base and end effector) get weight 1.
            lr: AdamW learning rate (3e-4).
            weight_decay: AdamW weight decay.
            lr_step_epochs: StepLR period in epochs (60 in the authors' runs).
            lr_gamma: StepLR factor (0.5).
            match_parameters: for a baseline backbone, pick its width so its parameter
                count matches the EGNN of width ``hidden`` (the ablation's protocol).
            pretrained: start from the weights of a shipped model (``panda``,
                ``multi_robot``); the architecture arguments must match it. Not saved as a
                hyperparameter: a checkpoint of this model holds its own weights.
        """
        super().__init__()
        if (beta_start is None) != (beta_warmup_steps == 0):
            raise ConfigError(
                "model.beta_start and model.beta_warmup_steps go together: set both for a KL "
                f"warm-up, neither for a constant beta (got beta_start={beta_start}, "
                f"beta_warmup_steps={beta_warmup_steps})."
            )
        self.save_hyperparameters(ignore=["pretrained"])
        node_dim = 3 + 6  # node type one-hot + goal se(3) log on every node
        if layout == "authors":
            self._build_authors_layout(node_dim)
            if pretrained is not None:
                self._load_shipped(pretrained)
            return
        width = hidden
        if backbone != "egnn" and match_parameters:
            width = matched_hidden(backbone, node_dim, 1, hidden, num_layers, mlp_hidden)
        self.width = width
        head = mlp_hidden or hidden
        gnn = dict(num_layers=num_layers, mlp_hidden=mlp_hidden, coord_gain=coord_gain)
        self.enc_full = build_backbone(backbone, node_dim, 1, width, **gnn)
        self.enc_partial = build_backbone(backbone, node_dim, 1, width, **gnn)
        self.decoder = build_backbone(backbone, latent_dim + width + node_dim, 1, width, **gnn)
        self.posterior_head = mlp([2 * width, head, 2 * latent_dim])
        self.prior_head = mlp([width, head, num_components * (2 * latent_dim + 1)])
        # Only built when used, so the weights of ``output=egnn`` models keep their keys.
        self.output_head = mlp([width, head, NUM_ANCHORS - 1]) if output == "anchors" else None
        if pretrained is not None:
            self._load_shipped(pretrained)

    def _build_authors_layout(self, node_dim: int) -> None:
        """``layout=authors``: their three GNNs and two heads (see module ``authors_layout``).

        Node embeddings are ``latent_dim`` wide, as their ``dim_latent_node_out``; the
        decoder's lifted "coordinates" are ``[z, prior embedding]``.
        """
        hp = self.hparams
        if hp.backbone != "egnn" or hp.output != "egnn":
            raise ConfigError(
                "model.layout=authors is the authors' EGNN network with its own output MLP; "
                f"it takes model.backbone=egnn and model.output=egnn (got backbone="
                f"{hp.backbone!r}, output={hp.output!r}). Set those, or layout=ours."
            )
        f, k, head = hp.latent_dim, hp.num_components, hp.mlp_hidden or hp.hidden

        def gnn(coord_dim: int, out_dim: int) -> LiftedEGNN:
            sizes = (hp.hidden, head, hp.num_layers)
            return LiftedEGNN(coord_dim, node_dim, 1, out_dim, *sizes, coord_gain=hp.coord_gain)

        self.width = f
        self.enc_full, self.enc_partial, self.decoder = gnn(3, f), gnn(3, f), gnn(2 * f, 3)
        self.posterior_head = BranchedHead(2 * f, head, (f, f))
        self.prior_head = BranchedHead(f, head, (k * f, k * f, k))
        self.output_head = None

    def _load_shipped(self, name: str) -> None:
        """Load the weights of shipped model ``name``; a different architecture is an error."""
        saved, state = read_shipped(name)
        hparams = saved_architecture(saved)
        wrong = [k for k in ARCHITECTURE if hparams[k] != self.hparams[k]]
        if wrong:
            shown = ", ".join(f"model.{k}={hparams[k]!r}" for k in wrong)
            raise ConfigError(
                f"model.pretrained={name!r} was trained with {shown}; this model has "
                f"{', '.join(f'{k}={self.hparams[k]!r}' for k in wrong)}. Set those keys."
            )
        self.load_state_dict(state)

    # ----------------------------------------------------------------- networks
    def _node_features(self, g: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Node type one-hot (per ``node_types``) and the goal's se(3) log on every node."""
        if self.hparams.node_types == "authors":
            types = authors_node_type(g["node_mask"]).to(g["goal"].dtype)
        else:
            types = g["node_type"]
        goal = g["goal"][..., None, :].expand(*types.shape[:-1], 6)
        feats = torch.cat([types, goal], dim=-1)
        return feats * g["node_mask"][..., None].to(feats.dtype)

    @staticmethod
    def _partial(g: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """Partial points ``P~`` and partial distances (unknown = 0).

        Unknown points start on p0: zero in the base frame, as section 4.3.3 states, but
        written as p0 so that a rigidly moved problem moves their start with it and the
        networks are E(3)-equivariant as a whole.
        """
        p0 = g["pos"][..., :1, :]
        pos = torch.where(g["anchor"][..., None], g["pos"], p0)
        dist = g["dist"] * g["known"].to(g["dist"].dtype)
        return pos, dist[..., None]

    def encode_prior(self, g: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, MixturePrior]:
        """``GNN_prior`` on the partial graph: node embeddings and ``p(Z | G~)``."""
        pos, dist = self._partial(g)
        h, _ = self.enc_partial(self._node_features(g), pos, dist, g["node_mask"])
        k, f = self.hparams.num_components, self.hparams.latent_dim
        out = self.prior_head(h)
        if self.hparams.layout == "authors":  # branches: means, log-stds, logits
            mu, log_std, logits = out.split([k * f, k * f, k], dim=-1)
            shape = (*h.shape[:-1], k, f)
            return h, MixturePrior(logits, mu.reshape(shape), log_std.reshape(shape).clamp(-7, 5))
        out = out.reshape(*h.shape[:-1], k, 2 * f + 1)
        prior = MixturePrior(out[..., 0], out[..., 1 : 1 + f], out[..., 1 + f :].clamp(-7, 5))
        return h, prior

    def encode_posterior(
        self, g: Mapping[str, torch.Tensor], h_partial: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``GNN_enc`` on the full graph: mean and log-std of ``q(Z | G)``, each ``(B, N, F)``."""
        h, _ = self.enc_full(self._node_features(g), g["pos"], g["dist"][..., None], g["node_mask"])
        out = self.posterior_head(torch.cat([h, h_partial], dim=-1))
        mu, log_std = out.chunk(2, dim=-1)
        return mu, log_std.clamp(-7, 5)

    def decode(
        self, g: Mapping[str, torch.Tensor], h_partial: torch.Tensor, z: torch.Tensor
    ) -> torch.Tensor:
        """``GNN_dec``: latent + partial graph -> mean node positions ``(..., N, 3)``.

        ``z`` may carry extra leading sample dimensions; the graph is broadcast over them and
        all samples go through the network as one batch.
        """
        lead = z.shape[: z.dim() - h_partial.dim()]
        pos, dist = self._partial(g)
        if self.hparams.layout == "authors":
            return self._decode_authors(g, h_partial, z, lead, dist)
        cond = torch.cat([h_partial, self._node_features(g)], dim=-1)
        feats = torch.cat([z, cond.expand(*lead, *cond.shape)], dim=-1)
        n = pos.shape[-2]
        batch = (-1, n)

        def flat(t: torch.Tensor, tail: tuple[int, ...]) -> torch.Tensor:
            return t.expand(*lead, *t.shape).reshape(*batch, *tail)

        mask, anchor = g["node_mask"], g["anchor"]
        if lead:
            feats = feats.reshape(*batch, feats.shape[-1])
            pos, dist = flat(pos, (3,)), flat(dist, (n, 1))
            mask = mask.expand(*lead, *mask.shape).reshape(batch)
            anchor = anchor.expand(*lead, *anchor.shape).reshape(batch)
        h, x = self.decoder(feats, pos, dist, mask)
        if self.output_head is not None:
            x = x + self._anchor_step(h, pos, anchor, mask)
        return x.reshape(*lead, *g["pos"].shape)

    def _decode_authors(self, g, h_partial, z, lead, dist) -> torch.Tensor:
        """``layout=authors``: lifted ``[z, h_partial]`` as coordinates, zero edge features,
        the points from the decoder's output MLP (their decoder sees no positions)."""
        n = h_partial.shape[-2]
        flat = lambda t: t.expand(*lead, *t.shape).reshape(-1, *t.shape[-2:])  # noqa: E731
        coords = torch.cat([z.reshape(-1, n, z.shape[-1]), flat(h_partial)], dim=-1)
        mask = g["node_mask"].expand(*lead, *g["node_mask"].shape).reshape(-1, n)
        zeros = torch.zeros_like(dist).expand(*lead, *dist.shape).reshape(-1, n, n, 1)
        points, _ = self.decoder(flat(self._node_features(g)), coords, zeros, mask)
        return points.reshape(*lead, *g["pos"].shape)

    def _anchor_step(
        self, h: torch.Tensor, pos: torch.Tensor, anchor: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """``output=anchors``: per node, a learnt combination of the anchor vectors.

        The vectors ``x, y, q0, pn, qn`` minus ``p0`` come from the partial graph's known
        points (the six anchors, in node order), so they rotate and reflect with the problem
        and ignore translations; the coefficients are functions of invariant features.
        """
        order = torch.argsort((~anchor).to(torch.uint8), dim=-1, stable=True)[..., :NUM_ANCHORS]
        points = torch.gather(pos, -2, order[..., None].expand(*order.shape, 3))
        vectors = points[..., 1:, :] - points[..., :1, :]  # (B, 5, 3)
        step = self.output_head(h) @ vectors  # (B, N, 5) @ (B, 5, 3)
        return step * mask[..., None].to(step.dtype)

    def forward(self, g: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """One training pass: posterior samples, reconstruction, and the ELBO's terms.

        The KL is averaged over ``kl_samples`` posterior draws; the first one is decoded.
        """
        h_partial, prior = self.encode_prior(g)
        mu, log_std = self.encode_posterior(g, h_partial)
        noise = torch.randn(self.hparams.kl_samples, *mu.shape, dtype=mu.dtype, device=mu.device)
        z = mu + torch.exp(log_std) * noise  # (K, B, N, F)
        recon = self.decode(g, h_partial, z[0])
        mask = g["node_mask"].to(z.dtype)
        # log q(z) of its own draws from the standard-normal noise: (z - mu) / std = noise.
        log_q = (-0.5 * noise * noise - log_std - 0.5 * _LOG_2PI).sum(-1)
        log_ratio = log_q - prior.log_prob(z)
        kl = (log_ratio * mask).sum(-1).mean(0)
        return {"recon": recon, "kl": kl, "prior": prior, "h_partial": h_partial, "mu": mu}

    def current_beta(self) -> float:
        """The KL weight at this optimiser step (see :func:`warmup_beta`)."""
        hp = self.hparams
        return warmup_beta(self.global_step, hp.beta, hp.beta_start, hp.beta_warmup_steps)

    # ------------------------------------------------------------------- losses
    def reconstruction(self, recon: torch.Tensor, g: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Per-problem weighted squared point error: ``rec_gain`` off anchors, 1 on anchors."""
        err = ((recon - g["pos"]) ** 2).sum(-1)
        anchor = g["anchor"].to(err.dtype)
        weight = anchor + self.hparams.rec_gain * (1.0 - anchor)
        return (err * weight * g["node_mask"].to(err.dtype)).sum(-1)

    def elbo(
        self, recon: torch.Tensor, kl: torch.Tensor, g: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        """Per-problem ELBO in nats at beta = 1 (Table 4.5's "test ELBO"), whatever ``beta``.

        The likelihood is the one the loss implies at beta = 1: each point is Gaussian with
        variance ``1 / (2 w)`` per coordinate, ``w = rec_gain`` off the anchors (so the
        width ``sigma_eps = sqrt(1 / (2 rec_gain))``, 0.224 m at ``rec_gain`` 10) and 1 on
        them. Then ``log N = -w |e|^2 - 3/2 log(pi / w)`` per node, and the ELBO is their sum
        over real nodes minus the KL; unlike ``val/loss`` it is comparable across ``beta``.
        """
        anchor = g["anchor"].to(recon.dtype)
        weight = anchor + self.hparams.rec_gain * (1.0 - anchor)
        log_norm = 1.5 * torch.log(torch.pi / weight) * g["node_mask"].to(recon.dtype)
        return -(self.reconstruction(recon, g) + log_norm.sum(-1)) - kl

    def _step(self, batch: Mapping[str, torch.Tensor], stage: str) -> torch.Tensor:
        out = self(batch)
        rec = self.reconstruction(out["recon"], batch).mean()
        kl = out["kl"].mean()
        beta = self.current_beta()
        loss = rec + beta * kl
        bs = batch["pos"].shape[0]
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=bs)
        self.log(f"{stage}/rec", rec, batch_size=bs)
        self.log(f"{stage}/kl", kl, batch_size=bs)
        if stage == "train" and self.hparams.beta_warmup_steps:
            self.log("train/beta", beta, batch_size=bs)
        if stage == "val":
            elbo = self.elbo(out["recon"], out["kl"], batch).mean()
            self.log("val/elbo_nats", elbo, batch_size=bs)
            # What inference sees (a prior sample) beside what training fits (the posterior).
            prior_z = out["prior"].sample(1)[0]
            for name, z in (("prior", prior_z), ("posterior", out["mu"])):
                err = self.point_error(self.decode(batch, out["h_partial"], z), batch)
                self.log(f"val/{name}_point_err", err, batch_size=bs)
        return loss

    @staticmethod
    def point_error(points: torch.Tensor, g: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Mean distance (m) between decoded and true points over the real nodes."""
        mask = g["node_mask"]
        return ((points - g["pos"]).norm(dim=-1) * mask).sum() / mask.sum()

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self):
        opt = torch.optim.AdamW(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay
        )
        sched = torch.optim.lr_scheduler.StepLR(
            opt, step_size=self.hparams.lr_step_epochs, gamma=self.hparams.lr_gamma
        )
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "epoch"}}

    # ----------------------------------------------------------------- sampling
    @torch.no_grad()
    def sample_points(
        self,
        g: Mapping[str, torch.Tensor],
        num_samples: int,
        generator: torch.Generator | None = None,
        chunk_edges: int | None = None,
    ) -> torch.Tensor:
        """Algorithm 1's first two lines: ``Z_N ~ p(Z | G~)``, ``P_N = GNN_dec(G~, Z_N)``.

        All samples of all goals form one batch of graphs, which the decoder takes in chunks
        of about ``chunk_edges`` node pairs (at least one graph per pass). None: on a GPU
        every graph in one call; on a CPU the chunk this machine measured fastest for this
        network width (:meth:`calibrated_chunk_edges`; the first call times it).

        Returns:
            ``(G, num_samples, N, 3)`` sampled point sets.
        """
        h_partial, prior = self.encode_prior(g)
        z = prior.sample(num_samples, generator).transpose(0, 1)  # (G, S, N, F)
        n = h_partial.shape[-2]
        flat = z.reshape(-1, *z.shape[2:])  # graph index = goal * S + sample
        goal_of = torch.arange(flat.shape[0], device=flat.device) // num_samples
        if chunk_edges is None:
            cpu = g["pos"].device.type == "cpu"
            chunk_edges = (
                self.calibrated_chunk_edges(g, h_partial, flat, goal_of) if cpu else 1 << 62
            )
        out = self._decode_chunks(g, h_partial, flat, goal_of, chunk_edges)
        return out.reshape(*z.shape[:2], n, 3)

    def _decode_chunks(self, g, h_partial, flat, goal_of, chunk_edges: int) -> torch.Tensor:
        """Decode graphs ``flat`` (latents; graph ``i`` of goal ``goal_of[i]``) in chunks."""
        n = h_partial.shape[-2]
        per_chunk = max(1, chunk_edges // (n * n))
        out = []
        for start in range(0, flat.shape[0], per_chunk):
            idx = goal_of[start : start + per_chunk]
            sub = {k: v[idx] for k, v in g.items()}
            out.append(self.decode(sub, h_partial[idx], flat[start : start + per_chunk]))
        return torch.cat(out)

    def calibrated_chunk_edges(self, g, h_partial, flat, goal_of) -> int:
        """This CPU's fastest decoder chunk for this width, timed once and then read back.

        The timing decodes enough of the call's own graphs (latents and goals reused, no
        random numbers drawn, so samples do not depend on whether it ran) to fill the
        largest candidate chunk, at each candidate size (:mod:`~robossl_ggik.chunking`).
        """
        width = self.hparams.mlp_hidden or self.hparams.hidden
        key = chunking.machine_key(width, flat.dtype)
        n = h_partial.shape[-2]
        graphs = -(-max(chunking.CANDIDATES) // (n * n))
        pick = torch.arange(graphs, device=flat.device) % flat.shape[0]
        cal_goal, cal_z = goal_of[pick], flat[pick]

        def seconds_per_graph(pairs: int) -> float:
            start = time.perf_counter()
            self._decode_chunks(g, h_partial, cal_z, cal_goal, pairs)
            return (time.perf_counter() - start) / graphs

        return chunking.calibrated_chunk(key, seconds_per_graph)


def saved_architecture(hparams: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`ARCHITECTURE` keys of saved hyperparameters, defaults for missing ones.

    A checkpoint saved before a key existed was trained with that key's default, which is
    chosen to reproduce it.
    """
    params = inspect.signature(GGIK.__init__).parameters
    return {k: hparams.get(k, params[k].default) for k in ARCHITECTURE}
