"""Stepping the structured model's filter one control at a time, for the latent MPC.

Training and prediction filter whole windows (:mod:`robossl_ssm.structured`); a controller
instead holds a :class:`Belief` and advances it as it chooses each control and sees each
frame, and its convex step (eq. 3.28, :mod:`robossl_ssm.mpc`) needs the dynamics linearised
along a candidate plan. Those three operations are kept here, apart from the model's
training and inference code; :class:`BeliefStepping` is mixed into
:class:`~robossl_ssm.structured.StructuredSSM` and uses its filter steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from robossl_ssm.lgssm import matvec

__all__ = ["Belief", "BeliefStepping"]


@dataclass(frozen=True)
class Belief:
    """The filter's state after a frame: ``p(z_t | x_{<=t}, u_{<t})`` and the GRU state.

    ``hidden`` has not yet read ``(z_t, u_t)``: the next control is still free (the MPC
    chooses it), so :meth:`BeliefStepping.advance` feeds it in.
    """

    mean: Tensor
    cov: Tensor
    hidden: Tensor


class BeliefStepping:
    """Start, advance and linearise a :class:`Belief` of a structured model.

    The host model provides ``infer``, ``dynamics``, ``_predict``, ``_measure`` and
    ``_update`` (the window filter's pieces).
    """

    @torch.no_grad()
    def start_belief(
        self, images: Tensor, actions: Tensor, heteroscedastic: bool | None = None
    ) -> Belief:
        """Filter a window of ``T`` frames with the ``T-1`` controls between them."""
        return self.infer(images, actions, heteroscedastic).belief

    @torch.no_grad()
    def advance(
        self, belief: Belief, action: Tensor, image: Tensor, heteroscedastic: bool | None = None
    ) -> Belief:
        """Apply control ``u_t`` and the next frame ``x_{t+1}`` ``(N, C, 64, 64)``."""
        step = self.dynamics(belief.mean, action, belief.hidden)
        mean, cov = self._predict(step, belief.mean, belief.cov, action)
        a, _, _, R, observed = self._measure(image[:, None], heteroscedastic)
        mean, cov, _ = self._update(a[:, 0], step.C, R[:, 0], observed[:, 0], mean, cov)
        return Belief(mean, cov, step.hidden)

    @torch.no_grad()
    def linearize_plan(self, belief: Belief, plan: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Roll the GRU along a plan ``(N, H, m)``: local ``A, B`` and the mean states.

        Returns:
            ``A (N, H, n, n)``, ``B (N, H, n, m)``, ``z (N, H+1, n)`` with ``z[:, 0]`` the belief.
        """
        z, hidden = belief.mean, belief.hidden
        As, Bs, zs = [], [], [z]
        for j in range(plan.shape[1]):
            step = self.dynamics(z, plan[:, j], hidden)
            z = matvec(step.A, z) + matvec(step.B, plan[:, j])
            hidden = step.hidden
            As.append(step.A)
            Bs.append(step.B)
            zs.append(z)
        return torch.stack(As, 1), torch.stack(Bs, 1), torch.stack(zs, 1)
