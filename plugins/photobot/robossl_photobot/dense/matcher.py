"""Correspondences from the learned dense descriptors (:mod:`.model`), behind the
:class:`~robossl_photobot.matchers.Matcher` protocol.

Both images are described at every pixel; a grid of every ``grid_step``-th pixel of each is
matched by mutual nearest neighbours in descriptor space (L2, the distance the loss
shapes), as the DINO matcher pairs best buddies. Pixels that are exactly black in image A
are the padding :func:`~robossl_photobot.pnp.pad_reference` adds and form no pair (a render
has no pure-black pixel). To spread the ``k`` matches over the scene, the pairs' concatenated
descriptors are clustered with K-means into ``k`` clusters, and each cluster gives its most
distinctive pair: the lowest ratio of nearest to second-nearest distance (Lowe's test, so a
wall pixel that matches a whole wall scores badly).

Descriptors trained with a saliency head (the privileged variant, :mod:`.cross_instance`)
keep only pairs whose pixels are both salient (probability above ``fg_threshold``), as the
DINO path keeps patches its CLS attention marks: the matches then fall on the subject, not on
walls and table, which differ between two scenes. Measured, that made the photos worse (k
matches bunched on a few small objects leave PnP without a usable pose), so the head is off in
``experiment=photobot/dense_privileged`` (plugins/photobot/docs/results.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from robossl.checkpoints import read_checkpoint, write_checkpoint
from robossl.errors import ConfigError
from robossl_photobot.dense.net import DescriptorNet
from robossl_photobot.matchers import Matches

__all__ = ["PRIVILEGED", "SHIPPED", "DenseMatcher", "dense_matcher", "export_dense", "load_dense"]

#: keys of the descriptor network inside a ``photobot.dense`` run's state dict
_NET = "net."
#: the package's trained descriptors (``dense_weights=shipped``), with their ``.sha256``
SHIPPED = Path(__file__).resolve().parent.parent / "weights" / "dense.ckpt"
#: the checkpoint key that says the descriptors saw privileged (cross-instance) pairs
PRIVILEGED = "photobot_dense_privileged"


def dense_weights_file(weights: str | Path = "shipped") -> Path:
    """The checkpoint ``weights`` names (``shipped``: :data:`SHIPPED`), checked to exist, so an
    evaluator can refuse a missing file when it is built, before any pair is scored.

    Raises:
        ConfigError: the file is not there, with how to make one.
    """
    if str(weights) == "shipped":
        if not SHIPPED.is_file():
            raise ConfigError(
                f"dense_weights=shipped: this installation has no {SHIPPED.name} in "
                f"{SHIPPED.parent}. Train descriptors with `robossl experiment=photobot/dense` "
                "and pass dense_weights=<run dir>/checkpoints/last.ckpt (`--dense-weights` of "
                "`robossl photobot workflow`); plugins/photobot/docs/results.md says why none "
                "is shipped."
            )
        return SHIPPED
    path = Path(weights).expanduser()
    if not path.is_file():
        raise ConfigError(
            f"dense_weights={path}: no such file. Give the checkpoints/last.ckpt of a "
            "`robossl experiment=photobot/dense` run (or `shipped` for the package's weights)."
        )
    return path


def dense_matcher(
    weights: str | Path = "shipped", privileged: bool = False, **kwargs
) -> DenseMatcher:
    """The dense matcher of ``weights``: ``shipped`` (:data:`SHIPPED`) or a checkpoint path,
    checked to be ``privileged`` or not (:func:`load_dense`)."""
    return DenseMatcher(load_dense(dense_weights_file(weights), privileged), **kwargs)


def load_dense(path: str | Path, privileged: bool | None = None) -> DescriptorNet:
    """The descriptor network of a ``photobot.dense`` checkpoint (a run's ``last.ckpt``, or
    the small form :func:`export_dense` writes), its checksum verified first.

    Args:
        privileged: whether the weights must have seen privileged cross-instance pairs
            (True: matcher ``dense_privileged``) or must not (False: ``dense``); None reads
            either. So a privileged network can never be scored as the self-supervised one.
    """
    net, trained_privileged = _read_dense(path)
    if privileged is not None and privileged != trained_privileged:
        kind, name, trained = (
            ("privileged", "dense_privileged", "with")
            if trained_privileged
            else ("self-supervised", "dense", "without")
        )
        raise ConfigError(
            f"dense_weights={path} hold {kind} descriptors (trained {trained} "
            f"dataset.cross_instance_pairs); select them as matcher `{name}`, so their "
            "results are reported under their own name."
        )
    return net


def _read_dense(path: str | Path) -> tuple[DescriptorNet, bool]:
    """The network of a ``photobot.dense`` checkpoint, in eval mode, and whether it saw
    privileged pairs; the file is read once."""
    data = read_checkpoint(dense_weights_file(path))
    try:
        h = data["hyper_parameters"]
        net = DescriptorNet(int(h["dim"]), int(h["width"]), float(h.get("saliency_weight", 0)) > 0)
        state = {k[len(_NET) :]: v for k, v in data["state_dict"].items() if k.startswith(_NET)}
        net.load_state_dict(state)
    except (KeyError, RuntimeError, TypeError, ValueError) as exc:
        raise ConfigError(
            f"dense_weights={path} is not a photobot.dense checkpoint ({exc}); give the "
            "checkpoints/last.ckpt of a `robossl experiment=photobot/dense` run."
        ) from exc
    return net.eval(), bool(data.get(PRIVILEGED, False))


def export_dense(source: str | Path, target: str | Path) -> Path:
    """Write the network of run checkpoint ``source`` alone (weights and sizes, no optimiser
    state) to ``target`` with its ``.sha256`` sidecar: the form shipped as package data."""
    net, privileged = _read_dense(source)
    state = {_NET + k: v for k, v in net.state_dict().items()}
    hyper = {
        "dim": net.dim,
        "width": net.level1[0].out_channels,
        "saliency_weight": float(net.saliency),
    }
    body = {"state_dict": state, "hyper_parameters": hyper, PRIVILEGED: privileged}
    return write_checkpoint(body, target)


class DenseMatcher:
    """Mutual-nearest-neighbour matches of learned dense descriptors (module docstring).

    Args:
        net: the descriptor network (:func:`load_dense`).
        grid_step: every this many pixels of each image are candidates.
        n_init: K-means restarts.
        random_state: seeds K-means, so the same input gives the same matches.
        fg_threshold: with a saliency head, the probability both pixels of a pair must
            exceed (ignored without one).
    """

    def __init__(
        self,
        net: DescriptorNet,
        grid_step: int = 2,
        n_init: int = 2,
        random_state=0,
        fg_threshold: float = 0.5,
    ):
        if grid_step < 1:
            raise ConfigError(f"grid_step={grid_step} must be a positive number of pixels")
        if not 0 <= fg_threshold < 1:
            raise ConfigError(f"fg_threshold={fg_threshold} must be a probability below 1")
        self.net = net.eval()
        self.grid_step, self.n_init, self.random_state = grid_step, n_init, random_state
        self.fg_threshold = fg_threshold

    def _grid(self, image: np.ndarray) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
        """Descriptors ``(n, D)`` at the grid pixels, the pixels ``(n, 2)`` and whether each
        is salient ``(n,)`` (all True without a saliency head)."""
        batch = torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1)[None].float() / 255
        with torch.inference_mode():
            descriptors, logits = self.net.describe(batch)
        step = self.grid_step
        rows, cols = np.mgrid[0 : image.shape[0] : step, 0 : image.shape[1] : step]
        rows, cols = rows.ravel(), cols.ravel()
        pixels = np.stack([cols, rows], 1)
        salient = np.ones(len(pixels), bool)
        if logits is not None:
            salient = torch.sigmoid(logits[0, rows, cols]).numpy() > self.fg_threshold
        return descriptors[0][:, rows, cols].T, pixels.astype(np.float64), salient

    def match(self, image_a: np.ndarray, image_b: np.ndarray, k: int) -> Matches:
        """Up to ``k`` mutual nearest neighbours (salient in both images, with a saliency
        head), one per K-means cluster."""
        from sklearn.cluster import KMeans

        desc_a, pix_a, salient_a = self._grid(image_a)
        desc_b, pix_b, salient_b = self._grid(image_b)
        content = image_a[pix_a[:, 1].astype(int), pix_a[:, 0].astype(int)].any(1)
        desc_a, pix_a = desc_a[content & salient_a], pix_a[content & salient_a]
        desc_b, pix_b = desc_b[salient_b], pix_b[salient_b]
        if len(desc_a) == 0 or len(desc_b) < 2:
            return Matches.empty()
        distance = torch.cdist(desc_a, desc_b)
        two = distance.topk(2, dim=1, largest=False)
        nearest_ab = two.indices[:, 0]
        nearest_ba = distance.argmin(0)
        mutual = nearest_ba[nearest_ab] == torch.arange(len(desc_a))
        pairs_a = torch.nonzero(mutual).flatten()
        if len(pairs_a) == 0:
            return Matches.empty()
        pairs_b = nearest_ab[pairs_a]
        ratio = (two.values[pairs_a, 0] / two.values[pairs_a, 1].clamp_min(1e-12)).numpy()
        clusters = min(k, len(pairs_a))
        joint = torch.cat([desc_a[pairs_a], desc_b[pairs_b]], 1).numpy().astype(np.float64)
        labels = KMeans(clusters, n_init=self.n_init, random_state=self.random_state).fit_predict(
            joint
        )
        chosen = [np.flatnonzero(labels == c)[ratio[labels == c].argmin()] for c in range(clusters)]
        chosen = np.array(sorted(chosen, key=lambda i: ratio[i]))
        return Matches(
            pix_a[pairs_a.numpy()[chosen]],
            pix_b[pairs_b.numpy()[chosen]],
            1.0 - ratio[chosen].astype(np.float64),
        )
