"""What every latent state-space model of chapter 3 offers its evaluators.

The structured model (sections 3.4-3.5) and the multimodal one (section 3.6) infer latent
states differently (Kalman smoothing of encoder measurements vs. a product of experts), but
the experiments ask the same of both: the inferred latents of a batch, a prediction from a
few conditioning frames, and, where the model has them, the measurement weightings of
section 3.5. :class:`LatentSSM` states that contract, so an evaluator checks
``isinstance(model, LatentSSM)`` once and never probes for attributes.

A *weighting* names how measurements are weighted at inference: ``heteroscedastic`` (eq.
3.20) or ``homoscedastic``. A model lists the ones it can be evaluated under in
:attr:`LatentSSM.weightings`; the multimodal model lists none, because its experts' own
variances weight each modality.
"""

from __future__ import annotations

import abc
from typing import Literal

from torch import Tensor

from robossl.errors import ConfigError
from robossl_ssm.networks import LatentRollout

__all__ = ["WEIGHTINGS", "LatentSSM", "Weighting"]

Weighting = Literal["heteroscedastic", "homoscedastic"]
#: Each weighting and whether it applies eq. 3.20.
WEIGHTINGS: dict[str, bool] = {"heteroscedastic": True, "homoscedastic": False}


class LatentSSM(abc.ABC):
    """The interface of a chapter-3 latent model, as the evaluators use it.

    ``weighting`` arguments take a name of :attr:`weightings`, or None for the model as
    configured. Both models save ``dim_z`` and ``action_dim`` among their hyperparameters.
    """

    @property
    def dim_z(self) -> int:
        """Latent state size n."""
        return self.hparams.dim_z

    @property
    def action_dim(self) -> int:
        """Control size m."""
        return self.hparams.action_dim

    @property
    @abc.abstractmethod
    def weightings(self) -> tuple[str, ...]:
        """Weightings this model can be evaluated under now (empty: none to choose)."""

    @abc.abstractmethod
    def latents(self, batch: dict, weighting: Weighting | None = None) -> Tensor:
        """Inferred latent means ``(N, T, n)`` of a batch (Figs. 3.3, 3.13)."""

    @abc.abstractmethod
    def predict(
        self,
        batch: dict,
        num_condition: int,
        horizon: int,
        weighting: Weighting | None = None,
        images: Tensor | None = None,
    ) -> LatentRollout:
        """Condition on ``num_condition`` frames, roll the dynamics ``horizon`` steps with the
        recorded controls and decode the images.

        Args:
            batch: ``image (N, T, C, 64, 64)``, ``action (N, T, m)`` and the model's other
                modalities.
            num_condition: k frames to condition on.
            horizon: H frames to predict (``k + H <= T``).
            weighting: one of :attr:`weightings`, or None.
            images: conditioning frames replacing ``batch["image"][:, :k]`` (e.g. corrupted).
        """

    def frame_weights(self, images: Tensor) -> Tensor:
        """The eq. 3.20 weights ``(N, T)`` of frames ``(N, T, C, 64, 64)``.

        Only for models whose :attr:`weightings` include ``heteroscedastic``.
        """
        raise ConfigError(f"{type(self).__name__} has no heteroscedastic frame weights")

    def check_weighting(self, weighting: str | None) -> None:
        """Raise ConfigError unless ``weighting`` is None or one of :attr:`weightings`."""
        if weighting is not None and weighting not in self.weightings:
            offered = ", ".join(self.weightings) or "none (leave weightings unset)"
            raise ConfigError(
                f"{type(self).__name__} cannot be evaluated with the {weighting!r} weighting; "
                f"it offers: {offered}"
            )
