"""The authors' network layout (``model.layout=authors``): their GNNs and heads, on our layers.

Their release wraps the same EGNN layers in more: each GNN lifts the 3-D coordinates and
the node features through MLPs of three hidden layers into the node width, runs the layers
on the *lifted* coordinates (so a rotation of the input does not rotate anything inside:
the network is not E(3)-equivariant) and ends in an output MLP on ``[x, h]``; the posterior
and prior heads have a shared hidden layer and one two-layer branch per output. Their
decoder takes no positions at all: its "coordinates" are ``[z, prior embedding]`` and its
edges carry zeros; the output MLP gives the points. This module builds that on our dense
:class:`~robossl_ggik.egnn.EGNNLayer` (the same size as theirs, 59,137 parameters at
nodes 64, MLPs 128), so the two layouts can be timed and trained as one code path; at
their ``train.sh`` widths it has their 1,366,242 parameters
(``plugins/ggik/docs/benchmarks/authors.md``). Differences kept from ours: the coordinate
weights start small (``coord_gain``), standard deviations are ``exp(log_std)`` clamped as
in our heads (theirs ``exp(logvar / 2)``), the mixture's logits are not softmaxed twice.
"""

from __future__ import annotations

import torch
from torch import nn

from robossl_ggik.egnn import EGNNLayer, mlp

#: Hidden layers of width ``mlp_hidden`` in their coordinate and feature lifts
#: (``num_graph_mlp_layers 2`` in ``train.sh``, plus the first).
LIFT_HIDDEN_LAYERS = 3


class LiftedEGNN(nn.Module):
    """One of the authors' GNNs: lifted coordinates and features, EGNN layers, output MLP.

    Called as :class:`~robossl_ggik.egnn.EGNN` (``h, x, e, node_mask``); returns the output
    MLP's ``(B, N, out_dim)`` in place of the features, and the lifted coordinates.
    """

    def __init__(
        self,
        coord_dim: int,
        node_dim: int,
        edge_dim: int,
        out_dim: int,
        hidden: int,
        mlp_hidden: int,
        num_layers: int,
        coord_gain: float = 1e-3,
    ):
        super().__init__()
        lift = [mlp_hidden] * LIFT_HIDDEN_LAYERS
        self.lift_x = mlp([coord_dim, *lift, hidden])
        self.lift_h = mlp([node_dim, *lift, hidden])
        self.layers = nn.ModuleList(
            EGNNLayer(hidden, edge_dim, mlp_hidden, coord_gain=coord_gain)
            for _ in range(num_layers)
        )
        self.out = mlp([2 * hidden, mlp_hidden, out_dim])

    def forward(
        self, h: torch.Tensor, x: torch.Tensor, e: torch.Tensor, node_mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        x, h = self.lift_x(x), self.lift_h(h)
        for layer in self.layers:
            h, x = layer(h, x, e, node_mask)
        return self.out(torch.cat([x, h], dim=-1)), x


class BranchedHead(nn.Module):
    """Their distribution head: a shared hidden layer, then one two-layer MLP per output.

    ``outputs`` are the widths of the branches (posterior: mean and log-std; prior: means,
    log-stds and mixture logits); :meth:`forward` concatenates them in that order.
    """

    def __init__(self, in_dim: int, mlp_hidden: int, outputs: tuple[int, ...]):
        super().__init__()
        self.trunk = mlp([in_dim, mlp_hidden], last_activation=True)
        self.branches = nn.ModuleList(mlp([mlp_hidden, mlp_hidden, k]) for k in outputs)

    def forward(self, v: torch.Tensor) -> torch.Tensor:
        t = self.trunk(v)
        return torch.cat([branch(t) for branch in self.branches], dim=-1)
