"""GNN backbones of GGIK: the equivariant EGNN and the ablation baselines of section 4.8.6.

Every backbone has one signature, ``forward(h, x, e, node_mask) -> (h, x)`` on dense batched
tensors (``(B, N, F)``, ``(B, N, 3)``, ``(B, N, N, E)``, ``(B, N)``), so the CVAE in
``model.py`` swaps them with one config key (``model.backbone``).

The baselines (MPNN, GAT, GCN, GraphSAGE) are torch-geometric layers. They are not
equivariant: coordinates enter as plain node features and leave through a linear head.
Their width is chosen by :func:`matched_hidden` so that each network has as close to the
EGNN's parameter count as the layer family allows, as the dissertation's ablation did.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, get_args

import torch
from torch import nn

from robossl.errors import ConfigError
from robossl_ggik.egnn import EGNN, mlp, pair_mask

#: The GNN families of ``model.backbone``: the EGNN and the four ablation baselines.
Backbone = Literal["egnn", "mpnn", "gat", "gcn", "sage"]
BACKBONES: tuple[str, ...] = get_args(Backbone)


def _dense_to_sparse(
    h: torch.Tensor, e: torch.Tensor, node_mask: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Flatten a batch of dense complete graphs into torch-geometric's ``(x, edge_index, attr)``."""
    b, n = node_mask.shape
    idx_b, idx_i, idx_j = pair_mask(node_mask).nonzero(as_tuple=True)
    edge_index = torch.stack([idx_b * n + idx_j, idx_b * n + idx_i])  # messages j -> i
    return h.reshape(b * n, -1), edge_index, e[idx_b, idx_i, idx_j]


class _PygBlock(nn.Module):
    """One non-equivariant layer: a torch-geometric convolution, then a residual node MLP."""

    def __init__(self, conv: nn.Module, hidden: int, uses: str):
        super().__init__()
        self.conv = conv
        self.uses = uses  # which edge input the conv takes: "attr", "weight" or "none"
        self.norm = nn.LayerNorm(hidden)
        self.update = mlp([2 * hidden, hidden, hidden])

    def forward(self, h: torch.Tensor, edge_index: torch.Tensor, attr: torch.Tensor):
        if self.uses == "attr":
            agg = self.conv(h, edge_index, edge_attr=attr)
        elif self.uses == "weight":
            agg = self.conv(h, edge_index, edge_weight=attr[:, 1])  # the graph distance
        else:
            agg = self.conv(h, edge_index)
        agg = nn.functional.silu(self.norm(agg))
        return h + self.update(torch.cat([h, agg], dim=-1))


def _conv_factory(name: str, hidden: int, edge_dim: int) -> tuple[Callable[[], nn.Module], str]:
    """The torch-geometric convolution of one ablation backbone and the edge input it takes."""
    from torch_geometric import nn as gnn

    if name == "mpnn":  # Gilmer et al.: edge-conditioned weights (NNConv), mean aggregation
        k = max(4, hidden // 8)

        def make() -> nn.Module:
            edge_net = nn.Sequential(
                nn.Linear(edge_dim, k), nn.SiLU(), nn.Linear(k, hidden * hidden)
            )
            return gnn.NNConv(hidden, hidden, edge_net, aggr="mean")

        return make, "attr"
    if name == "gat":
        heads = 4 if hidden % 4 == 0 else 1
        return (
            lambda: gnn.GATConv(
                hidden, hidden // heads, heads=heads, edge_dim=edge_dim, add_self_loops=False
            ),
            "attr",
        )
    if name == "gcn":
        return lambda: gnn.GCNConv(hidden, hidden, add_self_loops=True), "weight"
    if name == "sage":
        return lambda: gnn.SAGEConv(hidden, hidden, aggr="mean"), "none"
    raise ConfigError(f"model.backbone={name!r} is unknown; choose one of {', '.join(BACKBONES)}")


class PygBackbone(nn.Module):
    """A non-equivariant baseline: ``[h, x]`` -> convolutions -> ``h`` and ``x + head(h)``."""

    def __init__(self, kind: str, node_dim: int, edge_dim: int, hidden: int, num_layers: int):
        """Args:
        kind: ``mpnn``, ``gat``, ``gcn`` or ``sage``.
        node_dim: input node feature width (coordinates are appended to it).
        edge_dim: edge feature width (the squared point distance is appended to it).
        hidden: width of the layers.
        num_layers: number of convolution blocks.
        """
        super().__init__()
        self.hidden = hidden
        self.embed = nn.Linear(node_dim + 3, hidden)
        make, uses = _conv_factory(kind, hidden, edge_dim + 1)
        self.blocks = nn.ModuleList(_PygBlock(make(), hidden, uses) for _ in range(num_layers))
        self.coord_head = nn.Linear(hidden, 3)

    def forward(
        self, h: torch.Tensor, x: torch.Tensor, e: torch.Tensor, node_mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Same contract as :class:`robossl_ggik.egnn.EGNN`."""
        b, n = node_mask.shape
        rel = x[..., :, None, :] - x[..., None, :, :]
        edge = torch.cat([(rel * rel).sum(-1, keepdim=True), e], dim=-1)
        feats, edge_index, attr = _dense_to_sparse(
            self.embed(torch.cat([h, x], dim=-1)), edge, node_mask
        )
        for block in self.blocks:
            feats = block(feats, edge_index, attr)
        out = feats.reshape(b, n, self.hidden)
        return out, x + self.coord_head(out)


def build_backbone(
    kind: str,
    node_dim: int,
    edge_dim: int,
    hidden: int,
    num_layers: int,
    mlp_hidden: int | None = None,
    coord_gain: float = 1e-3,
) -> nn.Module:
    """Build one GNN of the CVAE (``GNN_enc``, ``GNN_prior`` or ``GNN_dec``).

    Args:
        kind: one of :data:`BACKBONES`.
        node_dim: input node feature width.
        edge_dim: edge feature width.
        hidden: layer width (for the baselines: pass :func:`matched_hidden`'s answer).
        num_layers: number of message-passing layers.
        mlp_hidden: EGNN only: hidden width of its MLPs (None: ``hidden``).
        coord_gain: EGNN only: init gain of its coordinate weights.

    Raises:
        ConfigError: for an unknown backbone name.
    """
    if kind == "egnn":
        return EGNN(
            node_dim,
            edge_dim,
            hidden=hidden,
            num_layers=num_layers,
            mlp_hidden=mlp_hidden,
            coord_gain=coord_gain,
        )
    if kind not in BACKBONES:
        raise ConfigError(
            f"model.backbone={kind!r} is unknown; choose one of {', '.join(BACKBONES)}"
        )
    return PygBackbone(kind, node_dim, edge_dim, hidden, num_layers)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


def matched_hidden(
    kind: str,
    node_dim: int,
    edge_dim: int,
    hidden: int,
    num_layers: int,
    mlp_hidden: int | None = None,
) -> int:
    """Width for ``kind`` whose parameter count is closest to the EGNN of width ``hidden``
    (and MLP width ``mlp_hidden``).

    Parameters grow monotonically with the width, so doubling then bisecting over widths
    (multiples of 4, so GAT's four heads divide it) finds the closest one in a few small builds.
    """
    if kind == "egnn":
        return hidden
    egnn = build_backbone("egnn", node_dim, edge_dim, hidden, num_layers, mlp_hidden)
    target = count_parameters(egnn)

    def params(width: int) -> int:
        return count_parameters(build_backbone(kind, node_dim, edge_dim, width, num_layers))

    hi = 1  # widths are 4 * w: grow until the target is passed, then bisect
    while params(4 * hi) < target and hi < 256:
        hi *= 2
    lo = hi // 2 + 1 if hi > 1 else 1
    while lo < hi:
        mid = (lo + hi) // 2
        if params(4 * mid) < target:
            lo = mid + 1
        else:
            hi = mid
    candidates = [4 * w for w in (lo - 1, lo) if w >= 1]
    return min(candidates, key=lambda w: abs(params(w) - target))
