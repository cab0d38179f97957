"""An action-metric term for the structured model's latent (ours, not the dissertation's).

Eq. 3.28 steers by ``||z - z_goal||``, so the latent MPC can only reach a goal whose latent
distance orders the distance the arm must travel. The ELBO does not ask for that: on the
velocity reacher the distance to the goal latent rose to about 1.5 rad of joint error and then
stayed flat (``docs/results.md``, sections 8.1 and 8.3), and even the true dynamics steered by
it ended 0.5-2.7 rad from the goal.

This term uses a signal the robot has without any labels, its own commands: with joint-velocity
controls, ``u_t + ... + u_{t+k-1}`` is the commanded joint displacement between frames ``t`` and
``t+k``. It penalises ``(||z_{t+k} - z_t|| / s - ||u_t + ... + u_{t+k-1}||)^2`` over the filtered
means of a window, for offsets ``k = 1..K``, with a learned scale ``s`` (the latent's units are
arbitrary, so the term does not care how large the latent is, only that its distances are
proportional to the commanded ones). The commands are what was asked, not what the arm did: at a
joint limit the limit guard holds the arm and the term sees a displacement that did not happen.
Keep ``K`` small enough that the commanded displacement stays under half a turn (with the
reacher's 1 rad/s and 0.5 s steps, three steps move each joint at most 1.5 rad), where a
distance around the shoulder's circle still grows with the angle.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

__all__ = ["ActionMetric"]


class ActionMetric(nn.Module):
    """The term's squared error per sequence, with its learned scale ``s`` (``log_scale``)."""

    def __init__(self):
        super().__init__()
        self.log_scale = nn.Parameter(torch.zeros(()))

    def forward(self, means: Tensor, actions: Tensor, observed: Tensor, offsets: int) -> Tensor:
        """Summed squared error ``(N,)`` over pairs ``(t, t + k)``, ``1 <= t``, ``k <= offsets``.

        Args:
            means: ``(N, T, n)`` filtered latent means (the first frame, a prior and a single
                measurement, is left out).
            actions: ``(N, T, m)`` controls, ``actions[:, t]`` applied after frame ``t``.
            observed: ``(N, T)`` bool; a pair counts only when both frames were observed.
            offsets: largest ``k``.
        """
        N, T, _ = means.shape
        scale = self.log_scale.exp()
        total = means.new_zeros(N)
        for k in range(1, min(offsets, T - 2) + 1):
            start, end = means[:, 1 : T - k], means[:, 1 + k :]
            latent = ((end - start).pow(2).sum(-1) + 1e-8).sqrt() / scale
            commands = actions.cumsum(1)
            commanded = (commands[:, k : T - 1] - commands[:, : T - 1 - k]).norm(dim=-1)
            both = (observed[:, 1 : T - k] & observed[:, 1 + k :]).to(means.dtype)
            total = total + ((latent - commanded).pow(2) * both).sum(1)
        return total
