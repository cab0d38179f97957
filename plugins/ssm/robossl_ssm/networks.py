"""Network building blocks of chapter 3 (section 3.8): encoders, decoders and the transition RNN.

Both latent models share these parts:

- :class:`ImageEncoder` / :class:`ImageDecoder`: the fully convolutional pair of Ha and
  Schmidhuber (2018) used by the dissertation: four stride-2 convolutions with kernel 4 and
  32-64-128-256 channels (a 64x64 image becomes 1024 features), linear mean and log-variance
  heads; the decoder maps back through a linear layer and transposed convolutions with kernels
  5, 5, 6, 6.
- :class:`WindowEncoder` / :class:`WindowDecoder`: 1-D convolutions for the proprioceptive and
  force-torque windows (32 samples per image frame in the synthetic pushing task, 10 in the
  MIT pushing data).
- :class:`MatrixMixture`: the GRU of eq. 3.12 that turns ``(z_{t-1}, u_{t-1}, h_t)`` into
  softmax weights over K globally learned base matrices, so ``A_t, B_t, C_t`` are convex
  combinations of them (Karl et al. 2017; Fraccaro et al. 2017).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch.nn.utils.parametrizations import weight_norm as _weight_norm

IMAGE_SIZE = 64
_LOGVAR_MIN, _LOGVAR_MAX = -12.0, 8.0


def maybe_weight_norm(module: nn.Module, enabled: bool) -> nn.Module:
    """Apply weight normalisation (Salimans and Kingma 2016) to a layer when ``enabled``."""
    return _weight_norm(module) if enabled else module


@dataclass(frozen=True)
class Gaussian:
    """A diagonal Gaussian given by its mean and log-variance (same shape)."""

    mean: Tensor
    logvar: Tensor

    @property
    def var(self) -> Tensor:
        """The variance ``exp(logvar)``."""
        return self.logvar.exp()

    def rsample(self) -> Tensor:
        """A reparameterised sample (gradients flow to mean and log-variance)."""
        return self.mean + torch.randn_like(self.mean) * (0.5 * self.logvar).exp()

    def log_prob(self, x: Tensor) -> Tensor:
        """Log-density summed over the last dimension."""
        return torch.distributions.Normal(self.mean, (0.5 * self.logvar).exp()).log_prob(x).sum(-1)


class GaussianHead(nn.Module):
    """Linear mean and log-variance heads on a feature vector.

    The log-variance bias starts at ``init_logvar`` (small noise): with unit initial noise the
    sampled code carries no signal about the input, and the decoder learns to ignore it
    (posterior collapse) long before the encoder's means spread out.
    """

    def __init__(
        self, in_features: int, out_features: int, weight_norm: bool = False, init_logvar=-4.0
    ):
        super().__init__()
        self.mean = maybe_weight_norm(nn.Linear(in_features, out_features), weight_norm)
        logvar = nn.Linear(in_features, out_features)
        nn.init.constant_(logvar.bias, init_logvar)
        self.logvar = maybe_weight_norm(logvar, weight_norm)

    def forward(self, h: Tensor) -> Gaussian:
        """Map features ``(..., in)`` to a diagonal Gaussian ``(..., out)``."""
        logvar = self.logvar(h).clamp(_LOGVAR_MIN, _LOGVAR_MAX)
        return Gaussian(self.mean(h), logvar)


class ImageTrunk(nn.Module):
    """The convolutional part of the image encoder: ``(B, C, 64, 64)`` to ``(B, 1024)``."""

    out_features = 256 * 2 * 2

    def __init__(self, channels: int = 1, weight_norm: bool = False):
        super().__init__()
        layers: list[nn.Module] = []
        widths = (channels, 32, 64, 128, 256)
        for c_in, c_out in zip(widths[:-1], widths[1:], strict=True):
            layers += [maybe_weight_norm(nn.Conv2d(c_in, c_out, 4, stride=2), weight_norm)]
            layers += [nn.ReLU()]
        self.net = nn.Sequential(*layers, nn.Flatten())

    def forward(self, x: Tensor) -> Tensor:
        """Features of a batch of images in [0, 1]."""
        return self.net(x)


class ImageEncoder(nn.Module):
    """Recognition network ``q(a | x)`` (eq. 3.10): conv trunk plus Gaussian heads."""

    def __init__(self, out_features: int, channels: int = 1, weight_norm: bool = False):
        super().__init__()
        self.trunk = ImageTrunk(channels, weight_norm)
        self.head = GaussianHead(ImageTrunk.out_features, out_features, weight_norm)

    def forward(self, x: Tensor) -> Gaussian:
        """Encode images ``(..., C, 64, 64)`` into a Gaussian ``(..., out_features)``."""
        lead = x.shape[:-3]
        g = self.head(self.trunk(x.reshape(-1, *x.shape[-3:])))
        return Gaussian(g.mean.reshape(*lead, -1), g.logvar.reshape(*lead, -1))


class ImageDecoder(nn.Module):
    """Generative network ``p(x | a)`` (eq. 3.11); returns per-pixel logits.

    Logits rather than intensities so the Bernoulli likelihood is computed stably; the mean
    image is ``sigmoid(logits)``.
    """

    def __init__(self, in_features: int, channels: int = 1, weight_norm: bool = False):
        super().__init__()
        self.linear = maybe_weight_norm(nn.Linear(in_features, 1024), weight_norm)
        # The first transposed convolution (kernel 5) acts on a 1x1 map, where it is exactly a
        # dense layer to 128 x 5 x 5; written as one it runs several times faster on CPU.
        self.first = maybe_weight_norm(nn.Linear(1024, 128 * 5 * 5), weight_norm)
        widths, kernels = (128, 64, 32, channels), (5, 6, 6)
        layers: list[nn.Module] = [nn.ReLU()]
        for i, k in enumerate(kernels):
            conv = nn.ConvTranspose2d(widths[i], widths[i + 1], k, stride=2)
            layers.append(maybe_weight_norm(conv, weight_norm))
            if i < len(kernels) - 1:
                layers.append(nn.ReLU())
        self.net = nn.Sequential(*layers)

    def forward(self, a: Tensor) -> Tensor:
        """Logits ``(..., C, 64, 64)`` for latent codes ``(..., in_features)``."""
        lead = a.shape[:-1]
        h = torch.relu(self.linear(a.reshape(-1, a.shape[-1])))
        logits = self.net(self.first(h).reshape(-1, 128, 5, 5))
        return logits.reshape(*lead, *logits.shape[1:])


def window_base(length: int) -> int:
    """Samples left of a window of ``length`` after the trunk's three stride-2 convolutions
    (each halves, rounding up)."""
    for _ in range(3):
        length = -(-length // 2)
    return length


class WindowTrunk(nn.Module):
    """1-D convolutions over a ``(length, channels)`` sensor window, to a feature vector."""

    def __init__(self, channels: int, length: int = 32, weight_norm: bool = False):
        super().__init__()
        layers: list[nn.Module] = []
        widths = (channels, 32, 64, 128)
        for c_in, c_out in zip(widths[:-1], widths[1:], strict=True):
            conv = nn.Conv1d(c_in, c_out, 3, stride=2, padding=1)
            layers += [maybe_weight_norm(conv, weight_norm), nn.ReLU()]
        self.net = nn.Sequential(*layers, nn.Flatten())
        self.out_features = 128 * window_base(length)

    def forward(self, w: Tensor) -> Tensor:
        """Features of windows ``(B, length, channels)``."""
        return self.net(w.transpose(-1, -2))


class WindowEncoder(nn.Module):
    """Expert for a sensor window: 1-D conv trunk plus Gaussian heads."""

    def __init__(self, channels: int, out_features: int, length: int = 32, weight_norm=False):
        super().__init__()
        self.trunk = WindowTrunk(channels, length, weight_norm)
        self.head = GaussianHead(self.trunk.out_features, out_features, weight_norm)

    def forward(self, w: Tensor) -> Gaussian:
        """Encode windows ``(..., length, channels)`` into a Gaussian ``(..., out_features)``."""
        lead = w.shape[:-2]
        g = self.head(self.trunk(w.reshape(-1, *w.shape[-2:])))
        return Gaussian(g.mean.reshape(*lead, -1), g.logvar.reshape(*lead, -1))


class WindowDecoder(nn.Module):
    """1-D transposed convolutions from a latent code to a ``(length, channels)`` window mean.

    The three transposed convolutions give ``8 * window_base(length)`` samples; a length that
    is not a multiple of 8 (the MIT data's 10 per frame) keeps the first ``length`` of them.
    """

    def __init__(self, in_features: int, channels: int, length: int = 32, weight_norm=False):
        super().__init__()
        self.length = length
        self.base = window_base(length)
        self.linear = maybe_weight_norm(nn.Linear(in_features, 128 * self.base), weight_norm)
        widths = (128, 64, 32, channels)
        layers: list[nn.Module] = []
        for i in range(3):
            conv = nn.ConvTranspose1d(widths[i], widths[i + 1], 4, stride=2, padding=1)
            layers.append(maybe_weight_norm(conv, weight_norm))
            if i < 2:
                layers.append(nn.ReLU())
        self.net = nn.Sequential(*layers)

    def forward(self, z: Tensor) -> Tensor:
        """Window means ``(..., length, channels)`` for codes ``(..., in_features)``."""
        lead = z.shape[:-1]
        h = torch.relu(self.linear(z.reshape(-1, z.shape[-1]))).reshape(-1, 128, self.base)
        out = self.net(h)[..., : self.length].transpose(-1, -2)
        return out.reshape(*lead, *out.shape[1:])


@dataclass(frozen=True)
class LocalMatrices:
    """One step of the transition network: local matrices and the next hidden state.

    Attributes:
        A: ``(N, n, n)`` maps ``z_t`` to ``z_{t+1}``.
        B: ``(N, n, m)`` maps ``u_t`` into ``z_{t+1}``.
        C: ``(N, l, n)`` measurement matrix of step ``t+1`` (None without emission bases).
        logvar: ``(N, n)`` transition log-variance (None when the noise is fixed).
        hidden: ``(N, hidden)`` GRU state after consuming ``(z_t, u_t)``.
        weights: ``(N, K)`` the softmax mixing weights.
    """

    A: Tensor
    B: Tensor
    C: Tensor | None
    logvar: Tensor | None
    hidden: Tensor
    weights: Tensor


class MatrixMixture(nn.Module):
    """GRU-weighted sum of K base matrices (eq. 3.12).

    ``A`` bases start at the identity (a near-constant state is the safe initial dynamics), ``B``
    and ``C`` small random, as in the authors' setup (REFERENCE.md).

    Args:
        dim_z: latent state size n.
        dim_u: control size m.
        dim_a: measurement size l, or None for a model without emission matrices.
        num_bases: K.
        hidden_size: GRU units.
        learn_variance: add a head for a state-dependent transition log-variance.
        init_scale: scale of the random ``B``/``C`` base initialisation.
        weight_norm: weight-normalise the mixing layer and the log-variance head, the layers
            of this network besides the GRU itself (section 3.8 leaves out only the GRU).
    """

    def __init__(
        self,
        dim_z: int,
        dim_u: int,
        dim_a: int | None,
        num_bases: int,
        hidden_size: int,
        learn_variance: bool = False,
        init_scale: float = 0.1,
        weight_norm: bool = False,
    ):
        super().__init__()
        self.dim_z, self.dim_u, self.dim_a = dim_z, dim_u, dim_a
        self.A = nn.Parameter(torch.eye(dim_z).repeat(num_bases, 1, 1))
        self.B = nn.Parameter(init_scale * torch.randn(num_bases, dim_z, dim_u))
        self.C = None
        if dim_a is not None:
            self.C = nn.Parameter(init_scale * torch.randn(num_bases, dim_a, dim_z))
        self.cell = nn.GRUCell(dim_z + dim_u, hidden_size)
        self.weights = maybe_weight_norm(nn.Linear(hidden_size, num_bases), weight_norm)
        self.logvar = None
        if learn_variance:
            self.logvar = maybe_weight_norm(nn.Linear(hidden_size, dim_z), weight_norm)
        self.z_init = nn.Parameter(torch.zeros(dim_z))

    def initial_hidden(self, batch: int, like: Tensor) -> Tensor:
        """A zero GRU state for ``batch`` sequences."""
        return like.new_zeros(batch, self.cell.hidden_size)

    def initial(self, batch: int, like: Tensor) -> LocalMatrices:
        """The step before the first frame: the GRU reads a learned state and a zero control.

        This supplies ``C`` for the first measurement, which eq. 3.12 otherwise leaves undefined.
        """
        z = self.z_init.expand(batch, -1).to(like)
        u = like.new_zeros(batch, self.dim_u)
        return self(z, u, self.initial_hidden(batch, like))

    def forward(self, z: Tensor, u: Tensor, hidden: Tensor) -> LocalMatrices:
        """One GRU step on ``(z_t, u_t)``: matrices of the transition to ``t+1``."""
        h = self.cell(torch.cat([z, u], -1), hidden)
        w = torch.softmax(self.weights(h), -1)
        mix = lambda bases: torch.einsum("nk,kij->nij", w, bases)  # noqa: E731
        C = mix(self.C) if self.C is not None else None
        logvar = None
        if self.logvar is not None:
            logvar = self.logvar(h).clamp(_LOGVAR_MIN, _LOGVAR_MAX)
        return LocalMatrices(mix(self.A), mix(self.B), C, logvar, h, w)


@dataclass(frozen=True)
class LatentRollout:
    """What both latent models return for "condition on k frames, then predict" (section 3.9.1).

    Attributes:
        images: ``(N, H, C, 64, 64)`` predicted frames in [0, 1].
        filtered: ``(N, k, n)`` filtered latent means of the conditioning frames.
        predicted: ``(N, H, n)`` latent means rolled out with the recorded controls.
    """

    images: Tensor
    filtered: Tensor
    predicted: Tensor


def check_image_batch(images: Tensor, name: str = "image") -> None:
    """Raise a clear ``ValueError`` unless ``images`` is ``(N, T, C, 64, 64)``."""
    if images.dim() != 5 or tuple(images.shape[-2:]) != (IMAGE_SIZE, IMAGE_SIZE):
        raise ValueError(
            f"batch['{name}'] must be (N, T, C, {IMAGE_SIZE}, {IMAGE_SIZE}) in [0, 1], "
            f"got shape {tuple(images.shape)}"
        )


def sanitize_frames(images: Tensor) -> tuple[Tensor, Tensor]:
    """Split frames into usable pixels and an observed-mask.

    A frame with any non-finite pixel is the "missing" case (a dropped or failed frame): it is
    zeroed so no NaN enters the networks, and its mask entry is False so inference skips it.

    Returns:
        ``(clean images, mask (N, T) bool)``.
    """
    finite = torch.isfinite(images).flatten(2).all(-1)
    clean = torch.where(torch.isfinite(images), images, torch.zeros((), dtype=images.dtype))
    return clean, finite
