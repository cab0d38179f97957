"""Which measurement weightings an evaluator compares on one trained model (section 3.9).

Training is the same with and without heteroscedastic weighting (eq. 3.20 acts at
inference), so one model evaluated both ways is the same-weights ablation of the chapter.
"""

from __future__ import annotations

from collections.abc import Sequence

from robossl_ssm.latent import LatentSSM

__all__ = ["metric_key", "weighting_modes"]


def weighting_modes(
    model: LatentSSM, requested: Sequence[str] | None
) -> list[tuple[str, str | None]]:
    """``(label, weighting)`` pairs to evaluate.

    None evaluates the model as configured (label ``""``, weighting None); a list such as
    ``["heteroscedastic", "homoscedastic"]`` evaluates it under each, labelled by name.

    Raises:
        ConfigError: the model does not offer a requested weighting.
    """
    if not requested:
        return [("", None)]
    for weighting in requested:
        model.check_weighting(weighting)
    return [(w, w) for w in requested]


def metric_key(*parts: str) -> str:
    """A metric name from its non-empty parts: ``metric_key("clean", "", "ssim") == "clean/ssim"``
    (a model evaluated as configured has no weighting label)."""
    return "/".join(p for p in parts if p)
