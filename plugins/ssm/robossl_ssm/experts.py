"""Product of Gaussian experts (section 3.6, eqs. 3.25-3.27).

The multimodal posterior at each step is the transition prior times one Gaussian expert per
modality. A product of Gaussians is Gaussian (Cao and Fleet 2014): precisions add, and the mean
is the precision-weighted average of the expert means. With diagonal covariances (section 3.8)
this is elementwise, so an expert can be confident in a few dimensions and vague in the rest.
"""

from __future__ import annotations

import torch
from torch import Tensor

from robossl_ssm.networks import Gaussian

_EPS = 1e-8


def product_of_experts(experts: list[Gaussian], mask: Tensor | None = None) -> Gaussian:
    """Combine diagonal Gaussian experts into their normalised product.

    Args:
        experts: Gaussians with equal shapes ``(..., n)``; the first is usually the prior.
        mask: optional ``(E, ...)`` bool (one row per expert, shape of the batch dims): False
            drops that expert for those entries (a missing frame). Keep one expert that is never
            masked (the prior), or an all-dropped entry has no defined product.

    Returns:
        The product ``N(mu, var)`` with ``1/var = sum 1/var_e`` and
        ``mu = var * sum mu_e / var_e``.

    Raises:
        ValueError: if no experts are given or their shapes differ.
    """
    if not experts:
        raise ValueError("product_of_experts needs at least one expert")
    shape = experts[0].mean.shape
    if any(e.mean.shape != shape or e.logvar.shape != shape for e in experts):
        raise ValueError(
            "product_of_experts: experts must share one shape, got "
            f"{[tuple(e.mean.shape) for e in experts]}"
        )
    precision = torch.stack([torch.exp(-e.logvar) for e in experts])
    if mask is not None:
        precision = precision * mask.to(precision.dtype)[..., None]
    means = torch.stack([e.mean for e in experts])
    total = precision.sum(0).clamp_min(_EPS)
    mean = (precision * means).sum(0) / total
    return Gaussian(mean, -torch.log(total))


def gaussian_kl(q: Gaussian, p: Gaussian) -> Tensor:
    """``KL(q || p)`` of diagonal Gaussians, summed over the last dimension."""
    ratio = torch.exp(q.logvar - p.logvar)
    sq = (q.mean - p.mean).pow(2) * torch.exp(-p.logvar)
    return 0.5 * (ratio + sq - 1.0 - (q.logvar - p.logvar)).sum(-1)
