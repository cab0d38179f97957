"""The pixelwise contrastive loss of Dense Object Nets (Florence, Manuelli and Tedrake, 2018).

Descriptors of a match are pulled together (squared L2 distance); those of a non-match are
pushed at least ``margin`` apart (squared hinge). The non-match term is averaged over the
*hard* non-matches only, those still inside the margin, so it keeps its weight as most
non-matches become easy (the paper's "scaling by hard negatives").
"""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

__all__ = ["ContrastiveTerms", "pixelwise_contrastive_loss"]


@dataclass(frozen=True)
class ContrastiveTerms:
    """The loss and its parts, for logging: ``hard_share`` is the share of non-matches still
    inside the margin (it falls as descriptors separate)."""

    loss: Tensor
    match: Tensor
    non_match: Tensor
    hard_share: Tensor


def pixelwise_contrastive_loss(
    descriptors_a: Tensor,
    descriptors_b: Tensor,
    match_a: Tensor,
    match_b: Tensor,
    non_a: Tensor,
    non_b: Tensor,
    margin: float = 0.5,
    non_match_weight: float = 1.0,
) -> ContrastiveTerms:
    """The loss of one image pair.

    Args:
        descriptors_a, descriptors_b: ``(D, H, W)`` descriptor images.
        match_a, match_b, non_a, non_b: ``(n,)`` row-major pixel indices
            (:class:`~robossl_photobot.dense.pairs.PixelPairs`).
        margin: the distance non-matches are pushed to.
        non_match_weight: weight of the non-match term against the match term.
    """
    a = descriptors_a.flatten(1)
    b = descriptors_b.flatten(1)
    zero = a.sum() * 0
    match = ((a[:, match_a] - b[:, match_b]) ** 2).sum(0).mean() if len(match_a) else zero
    if len(non_a):
        distance = (a[:, non_a] - b[:, non_b]).pow(2).sum(0).add(1e-12).sqrt()
        hinge = (margin - distance).clamp_min(0) ** 2
        hard = (hinge > 0).sum()
        non_match = hinge.sum() / hard.clamp_min(1)
        hard_share = hard.float() / len(non_a)
    else:
        non_match, hard_share = zero, zero
    return ContrastiveTerms(match + non_match_weight * non_match, match, non_match, hard_share)
