"""Placing baselines the BC policy is measured against (issue 20, section 2).

``pvp.mean_trajectory``, the baseline without vision:

The policy of section 5.3.3 reads the wrist camera; whether it uses what it sees shows only
against a policy that cannot. This one plays, at step ``t`` of every rollout, the mean of
the training demonstrations' actions at step ``t`` (relative moves, eq 5.4, and the gripper
command, which the placing evaluator thresholds at 0.5, so it opens when most
demonstrations have). Past the longest demonstration it holds still with the gripper open.
Its only input is the step count: it places when the object's goal sits where the average
demonstration ended, and nowhere else. It trains like any run's model, so the same
``pvp.placing`` evaluator scores it (``model=pvp_mean_trajectory``).

``pvp.reversal_oracle``, **an oracle**, the ceiling of any policy that imitates PvP: it
plays the noise-free reversal of the very retrieval that brought the object to its start
(``PickResult.expert``, what PvP would record from that pick), open loop. It knows the
path the object came by, which no policy sees, so it is never a result, only the bound:
where it fails, the pick or the retrieval moved the object in the hand and reversing the
hand's motion cannot put it back.
"""

from __future__ import annotations

import math

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from robossl.errors import ConfigError
from robossl.validation import PositiveInt
from robossl_pvp.policy import ACTION_DIM, normalize_actions

__all__ = ["MeanTrajectory", "ReversalOracle", "step_means"]


def step_means(actions: list[np.ndarray], length: int) -> np.ndarray:
    """``(length, 7)`` mean action at each step over episodes that reach it; past every
    episode's end, the open-gripper hold (zeros)."""
    means = np.zeros((length, ACTION_DIM), np.float32)
    for t in range(length):
        at_t = [a[t] for a in actions if len(a) > t]
        if at_t:
            means[t] = np.mean(at_t, axis=0)
    return means


class MeanTrajectory(L.LightningModule):
    """Time-indexed mean of the training actions: no vision, no state, one counter.

    Args:
        max_length: steps kept (rollouts longer than this hold still, gripper open).
    """

    def __init__(self, max_length: PositiveInt = 120):
        super().__init__()
        self.save_hyperparameters()
        self.register_buffer("means", torch.full((max_length, ACTION_DIM), math.nan))
        self.register_buffer("action_low", torch.full((ACTION_DIM,), math.nan))
        self.register_buffer("action_high", torch.full((ACTION_DIM,), math.nan))
        self._step = 0

    def setup(self, stage: str) -> None:
        """Average the datamodule's training demonstrations step by step before fit."""
        if stage != "fit" or self.trainer.datamodule is None:
            return
        data = self.trainer.datamodule
        if not hasattr(data, "train_actions"):
            raise ConfigError(
                f"`model=pvp.mean_trajectory` needs a dataset with train_actions() (pvp.demos); "
                f"{type(data).__name__} has none."
            )
        actions = data.train_actions()
        self.means.copy_(torch.from_numpy(step_means(actions, self.hparams.max_length)))
        low, high = data.action_stats()
        self.action_low.copy_(torch.as_tensor(low))
        self.action_high.copy_(torch.as_tensor(high))

    def start_rollout(self, pick=None) -> None:
        """A new rollout: the step count restarts at 0 (the pick is not looked at)."""
        self._step = 0

    @torch.no_grad()
    def act(self, frames: Tensor) -> Tensor:
        """The mean action of the current step (``frames`` are ignored), then count a step."""
        if torch.isnan(self.means).any():
            raise ConfigError(
                "pvp.mean_trajectory has no means: it was neither fitted (fit=true with "
                "dataset=pvp_demos) nor loaded from its checkpoint."
            )
        inside = self._step < len(self.means)
        action = self.means[self._step] if inside else torch.zeros(ACTION_DIM)
        self._step += 1
        return action.clone()

    # ---------------------------------------------------------------------- Lightning
    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        """Nothing to learn by gradient: the means are set in :meth:`setup`."""
        return None

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        """Logs ``val/loss`` and ``val/action_mse``: the mean action's squared error on the
        held-out steps, in the BC policy's normalised units (comparable with its own)."""
        steps = batch["step"].clamp_max(len(self.means) - 1)
        low, high = self.action_low, self.action_high
        error = F.mse_loss(
            normalize_actions(self.means[steps], low, high),
            normalize_actions(batch["action"], low, high),
        )
        size = batch["action"].shape[0]
        self.log("val/loss", error, batch_size=size)
        self.log("val/action_mse", error, batch_size=size)

    def configure_optimizers(self) -> None:
        """No parameters: Lightning runs the epoch without an optimizer."""
        return None


class ReversalOracle(L.LightningModule):
    """An oracle: the noise-free reversal of each rollout's own retrieval, open loop.

    Nothing is trained or loaded; run it with ``fit=false``.
    """

    def __init__(self):
        super().__init__()
        self._actions: np.ndarray | None = None
        self._step = 0

    def start_rollout(self, pick=None) -> None:
        """Take the pick's expert place actions (``PickResult.expert``) to play."""
        expert = getattr(pick, "expert", None)
        if expert is None:
            raise ConfigError(
                "pvp.reversal_oracle plays the reversal of the pick it starts from, so it "
                "runs only under an evaluator that hands it the pick (pvp.placing)."
            )
        self._actions, self._step = np.asarray(expert, np.float32), 0

    @torch.no_grad()
    def act(self, frames: Tensor) -> Tensor:
        """The next expert action (``frames`` are ignored); past its end, hold still, open."""
        if self._actions is None:
            raise ConfigError("pvp.reversal_oracle: start_rollout(pick) was not called")
        inside = self._step < len(self._actions)
        action = self._actions[self._step] if inside else np.zeros(ACTION_DIM, np.float32)
        self._step += 1
        return torch.from_numpy(np.array(action))
