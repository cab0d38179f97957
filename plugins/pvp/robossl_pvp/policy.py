"""``pvp.bc``: the behaviour-cloning placing policy of section 5.3.3.

A ResNet18 reads the current and three previous wrist frames stacked into 12 channels, an
MLP maps its features to the parameters of the action distribution, and training minimises
the negative log-likelihood of the demonstrated actions (eq. 5.8). Two action
representations, as in Table 5.1:

- ``head="gaussian"``: a unimodal Gaussian with a fixed standard deviation, whose negative
  log-likelihood is the mean squared error up to constants: the dissertation's
  "deterministic" policy.
- ``head="gmm"``: a mixture of ``num_modes`` (5) Gaussians with diagonal covariances, as in
  robomimic's BC-GMM: means squashed by ``tanh`` (actions live in [-1, 1]), scales
  ``softplus(.) + min_std`` so none collapses to zero, mixture weights from logits.

Actions are normalised to [-1, 1] per dimension with the range of the training actions,
which the datamodule reports (``action_stats() -> (low, high)``). The range is kept in the
buffers ``action_low``/``action_high``, so a checkpoint acts without the data it was
trained on.

Low-noise evaluation (section 5.3.3, after Wang et al. 2020 and Mandlekar et al. 2021): the
standard deviations are taken to zero at control time, so :meth:`BCPolicy.act` returns the
Gaussian's mean, and for the mixture the mean of its most likely mode, deterministically.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Literal

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from robossl.errors import ConfigError
from robossl.evaluation import model_state
from robossl.validation import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt
from robossl_pvp.resnet import ResNet18

__all__ = [
    "ACTION_DIM",
    "NUM_FRAMES",
    "BCPolicy",
    "FrameStack",
    "normalize_actions",
    "stack_frames",
]

ACTION_DIM = 7  # relative translation (3), rotation vector (3), gripper (1): eq. 5.4
NUM_FRAMES = 4  # the current wrist frame and the three before it


def stack_frames(frames: Sequence[np.ndarray]) -> Tensor:
    """The policy input of one step: the last ``NUM_FRAMES`` RGB frames as ``(12, S, S)``.

    Args:
        frames: ``(S, S, 3)`` uint8 frames, oldest first, the current one last. Fewer than
            four (the first steps of an episode) are padded at the front with copies of the
            oldest, so the first step sees the current frame four times.

    Returns:
        float32 in [0, 1], channels ordered oldest to current, RGB within each frame.
    """
    if not frames:
        raise ValueError("stack_frames needs at least the current frame")
    window = list(frames[-NUM_FRAMES:])
    window = [window[0]] * (NUM_FRAMES - len(window)) + window
    stacked = np.concatenate([np.asarray(f) for f in window], axis=-1)  # (S, S, 12)
    return torch.from_numpy(stacked).permute(2, 0, 1).float().div_(255.0)


def normalize_actions(action: Tensor, low: Tensor, high: Tensor) -> Tensor:
    """Actions in the units of eq. 5.4 to [-1, 1] by the per-dimension range ``[low, high]``
    (a constant dimension maps to 0)."""
    centre = (high + low) / 2
    half = ((high - low) / 2).clamp_min(1e-6)
    return ((action - centre) / half).clamp(-1.0, 1.0)


class FrameStack:
    """The frame history of one rollout: :meth:`push` each observation, get the input."""

    def __init__(self):
        self.frames: deque[np.ndarray] = deque(maxlen=NUM_FRAMES)

    def push(self, rgb: np.ndarray) -> Tensor:
        """Add the current ``(S, S, 3)`` uint8 frame; return the ``(12, S, S)`` input."""
        self.frames.append(rgb)
        return stack_frames(list(self.frames))


class GaussianHead(nn.Module):
    """Unimodal Gaussian with a fixed std: the mean is the action, the loss the MSE."""

    def __init__(self, features: int, action_dim: int):
        super().__init__()
        self.linear = nn.Linear(features, action_dim)

    def forward(self, h: Tensor) -> Tensor:
        """Means in [-1, 1], ``(B, A)``."""
        return torch.tanh(self.linear(h))

    def loss(self, h: Tensor, target: Tensor) -> Tensor:
        """Mean squared error of the mean (the NLL for a fixed std, up to constants)."""
        return F.mse_loss(self(h), target)

    def mode(self, h: Tensor) -> Tensor:
        """The low-noise action: the mean."""
        return self(h)


class MixtureHead(nn.Module):
    """Mixture of ``num_modes`` diagonal Gaussians (robomimic's BC-GMM parametrisation)."""

    def __init__(self, features: int, action_dim: int, num_modes: int, min_std: float):
        super().__init__()
        self.num_modes, self.action_dim, self.min_std = num_modes, action_dim, min_std
        self.linear = nn.Linear(features, num_modes * (2 * action_dim + 1))

    def forward(self, h: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """``(logits (B, K), means (B, K, A) in [-1, 1], stds (B, K, A) >= min_std)``."""
        k, a = self.num_modes, self.action_dim
        out = self.linear(h)
        logits = out[:, :k]
        means = torch.tanh(out[:, k : k + k * a]).reshape(-1, k, a)
        stds = F.softplus(out[:, k + k * a :]).reshape(-1, k, a) + self.min_std
        return logits, means, stds

    def log_prob(self, h: Tensor, target: Tensor) -> Tensor:
        """``log p(target | h)`` per sample, ``(B,)``: log-sum-exp over the modes."""
        logits, means, stds = self(h)
        z = (target[:, None, :] - means) / stds
        per_mode = -0.5 * z.square() - stds.log() - 0.5 * math.log(2 * math.pi)
        return torch.logsumexp(F.log_softmax(logits, -1) + per_mode.sum(-1), dim=-1)

    def loss(self, h: Tensor, target: Tensor) -> Tensor:
        """Mean negative log-likelihood over the batch."""
        return -self.log_prob(h, target).mean()

    def mode(self, h: Tensor) -> Tensor:
        """The low-noise action: the mean of the most likely mode."""
        logits, means, _ = self(h)
        best = logits.argmax(-1)
        return means[torch.arange(means.shape[0], device=means.device), best]


class BCPolicy(L.LightningModule):
    """BC placing policy: ResNet18 on 4 stacked wrist frames, Gaussian or 5-mode GMM head.

    Args:
        head: ``"gaussian"`` (fixed std = MSE, the "deterministic" policy) or ``"gmm"``.
        num_modes: mixture components of the ``gmm`` head (5 in the dissertation).
        min_std: floor added to the mixture's softplus scales (robomimic: 1e-4).
        width: channels of the ResNet's first stage (64: ResNet18; 8 or 16: a tiny network
            for CPU tests and the quick experiment).
        hidden: widths of the MLP's hidden layers between the ResNet features and the head.
        lr: Adam learning rate.
        weight_decay: Adam (L2) weight decay.
        crop: pixels taken off the frames' side. Training then reads a random
            ``(S - crop)`` square window of each sample (one window for its four stacked
            frames), validation and control the centre window: robomimic's crop
            randomiser, an augmentation the dissertation does not mention (0: off).
    """

    def __init__(
        self,
        head: Literal["gaussian", "gmm"] = "gmm",
        num_modes: PositiveInt = 5,
        min_std: PositiveFloat = 1e-4,
        width: PositiveInt = 64,
        hidden: Sequence[PositiveInt] = (1024, 1024),
        lr: PositiveFloat = 1e-4,
        weight_decay: NonNegativeFloat = 0.0,
        crop: NonNegativeInt = 0,
    ):
        super().__init__()
        hidden = [int(h) for h in hidden]
        self.save_hyperparameters()
        self.backbone = ResNet18(3 * NUM_FRAMES, width)
        layers, size = [], self.backbone.num_features
        for h in hidden:
            layers += [nn.Linear(size, h), nn.ReLU()]
            size = h
        self.mlp = nn.Sequential(*layers)
        if head == "gmm":
            self.head = MixtureHead(size, ACTION_DIM, num_modes, min_std)
        else:
            self.head = GaussianHead(size, ACTION_DIM)
        self.register_buffer("action_low", torch.full((ACTION_DIM,), math.nan))
        self.register_buffer("action_high", torch.full((ACTION_DIM,), math.nan))

    # ------------------------------------------------------------ action normalisation
    def set_action_stats(self, low: Tensor | np.ndarray, high: Tensor | np.ndarray) -> None:
        """Set the per-dimension range of the training actions, mapped to [-1, 1]."""
        low = torch.as_tensor(low, dtype=torch.float32).reshape(-1)
        high = torch.as_tensor(high, dtype=torch.float32).reshape(-1)
        if low.shape != (ACTION_DIM,) or high.shape != (ACTION_DIM,) or (high < low).any():
            raise ConfigError(
                f"Action statistics must be (low, high) of {ACTION_DIM} values each with "
                f"low <= high; got {low.tolist()} and {high.tolist()}."
            )
        self.action_low.copy_(low)
        self.action_high.copy_(high)

    def _scale(self) -> tuple[Tensor, Tensor]:
        if torch.isnan(self.action_low).any():
            raise ConfigError(
                "The policy has no action statistics: it was neither trained (the datamodule "
                "sets them) nor loaded from a pvp.bc checkpoint."
            )
        centre = (self.action_high + self.action_low) / 2
        half = ((self.action_high - self.action_low) / 2).clamp_min(1e-6)
        return centre, half

    def normalize(self, action: Tensor) -> Tensor:
        """Actions in the units of eq. 5.4 to [-1, 1] (a constant dimension maps to 0)."""
        self._scale()
        return normalize_actions(action, self.action_low, self.action_high)

    def denormalize(self, action: Tensor) -> Tensor:
        """Inverse of :meth:`normalize`."""
        centre, half = self._scale()
        return action * half + centre

    # -------------------------------------------------------------------- the network
    def features(self, frames: Tensor) -> Tensor:
        """MLP features ``(B, hidden[-1])`` of ``(B, 12, S, S)`` frames in [0, 1]."""
        if frames.ndim != 4 or frames.shape[1] != 3 * NUM_FRAMES:
            raise ValueError(
                f"BCPolicy expects frames (B, {3 * NUM_FRAMES}, S, S), got {tuple(frames.shape)}"
            )
        return self.mlp(self.backbone(self._window(frames)))

    def _window(self, frames: Tensor) -> Tensor:
        """The ``crop`` window: random per sample in training, the centre otherwise."""
        crop, size = self.hparams.crop, frames.shape[-1]
        if crop == 0:
            return frames
        if crop >= size:
            raise ConfigError(f"model.crop={crop} leaves nothing of {size}x{size} frames")
        side = size - crop
        if not self.training:
            start = crop // 2
            return frames[..., start : start + side, start : start + side]
        rows, cols = torch.randint(0, crop + 1, (2, frames.shape[0])).tolist()
        return torch.stack(
            [f[:, r : r + side, c : c + side] for f, r, c in zip(frames, rows, cols, strict=True)]
        )

    def loss(self, frames: Tensor, action: Tensor) -> Tensor:
        """The BC loss (eq. 5.8, per sample): NLL of the normalised demonstrated actions."""
        return self.head.loss(self.features(frames), self.normalize(action))

    def start_rollout(self, pick=None) -> None:
        """A new rollout. Nothing to reset: the frame stack is the policy's only memory, and
        the pick (what the evaluator started from) is not the policy's to see."""

    @torch.no_grad()
    def act(self, frames: Tensor) -> Tensor:
        """Low-noise action(s) for ``(12, S, S)`` or ``(B, 12, S, S)`` frames.

        Runs in eval mode (BatchNorm with its running statistics), restoring the mode the
        model was in. Returns ``(7,)`` or ``(B, 7)`` actions in the units of eq. 5.4.
        """
        single = frames.ndim == 3
        batch = (frames[None] if single else frames).to(self.device, torch.float32)
        with model_state(self, train=False):
            action = self.denormalize(self.head.mode(self.features(batch)))
        return action[0] if single else action

    # ---------------------------------------------------------------------- Lightning
    def setup(self, stage: str) -> None:
        """Take the action range from the run's datamodule before training starts."""
        if stage != "fit" or self.trainer.datamodule is None:
            return
        stats = getattr(self.trainer.datamodule, "action_stats", None)
        if stats is None:
            raise ConfigError(
                f"`model=pvp.bc` needs a dataset with action_stats() (pvp.demos); "
                f"{type(self.trainer.datamodule).__name__} has none."
            )
        self.set_action_stats(*stats())

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        """One BC step; logs ``train/loss``."""
        loss = self.loss(batch["frames"], batch["action"])
        self.log("train/loss", loss, prog_bar=True, batch_size=batch["action"].shape[0])
        return loss

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        """Logs ``val/loss`` and ``val/action_mse`` (low-noise action, normalised units)."""
        h = self.features(batch["frames"])
        target = self.normalize(batch["action"])
        size = target.shape[0]
        self.log("val/loss", self.head.loss(h, target), prog_bar=True, batch_size=size)
        self.log("val/action_mse", F.mse_loss(self.head.mode(h), target), batch_size=size)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        """Adam over all parameters."""
        return torch.optim.Adam(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay
        )
