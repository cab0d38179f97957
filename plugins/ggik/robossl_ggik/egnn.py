"""E(n)-equivariant graph network (dissertation section 4.5, Satorras et al. 2021), dense.

The graphs of GGIK are small and complete (18 nodes for a Panda), so every tensor here is
dense: node features ``(B, N, F)``, coordinates ``(B, N, 3)``, edge features ``(B, N, N, E)``
and a node mask ``(B, N)`` for padded nodes. Messages are plain batched matmuls, no scatter.

Unlike the authors' release, coordinates stay 3-D all the way through: they enter only
through squared distances (invariant) and leave only through the weighted sum of relative
vectors (equivariant), so the network is exactly E(3)-equivariant (rotations, reflections,
translations), which ``plugins/ggik/tests/test_egnn.py`` checks to 1e-6 in float64.
"""

from __future__ import annotations

import torch
from torch import nn


def mlp(sizes: list[int], *, norm: bool = True, last_activation: bool = False) -> nn.Sequential:
    """Linear layers with SiLU (+ LayerNorm before each activation), the dissertation's choice.

    Args:
        sizes: layer widths, input first, output last.
        norm: LayerNorm before every hidden activation.
        last_activation: also normalise and activate the output layer.
    """
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_activation:
            if norm:
                layers.append(nn.LayerNorm(sizes[i + 1]))
            layers.append(nn.SiLU())
    return nn.Sequential(*layers)


def pair_mask(node_mask: torch.Tensor) -> torch.Tensor:
    """``(B, N)`` node mask -> ``(B, N, N)`` mask of pairs of valid, distinct nodes."""
    n = node_mask.shape[-1]
    eye = torch.eye(n, dtype=torch.bool, device=node_mask.device)
    return node_mask[..., :, None] & node_mask[..., None, :] & ~eye


class EGNNLayer(nn.Module):
    """One E(n)-equivariant message-passing layer on a dense complete graph (Eqs. 4.10-4.11).

    ``m_ij = phi_e(h_i, h_j, |x_i - x_j|^2, e_ij)``,
    ``x_i <- x_i + C sum_j (x_i - x_j) phi_x(m_ij)`` with ``C = 1 / (n_i - 1)``,
    ``h_i <- h_i + phi_h(h_i, sum_j m_ij)``.

    The first linear map of ``phi_e`` is split into a part for ``h_i``, one for ``h_j`` and
    one for the edge terms, so the ``(B, N, N, 2F)`` concatenation is never built: two
    ``(B, N, F) @ (F, H)`` products are broadcast-added to the edge term.

    Messages ``m_ij`` are as wide as the node features, and the three MLPs have hidden layers
    of ``mlp_hidden``: the authors' configuration is nodes and messages 64 wide inside MLPs
    128 wide. With ``mlp_hidden == hidden`` (the default) every tensor is ``hidden`` wide.
    """

    def __init__(
        self,
        hidden: int,
        edge_dim: int,
        mlp_hidden: int | None = None,
        *,
        coord_tanh: bool = False,
        coord_gain: float = 1e-3,
    ):
        """Build the three MLPs.

        Args:
            hidden: node feature width (input and output).
            edge_dim: number of invariant edge features ``e_ij`` (distances of the graph).
            mlp_hidden: width of the hidden layers of ``phi_e``, ``phi_x`` and ``phi_h``
                (default ``hidden``); messages are ``hidden`` wide.
            coord_tanh: squash ``phi_x`` with tanh (bounded coordinate steps).
            coord_gain: init gain of ``phi_x``'s last layer; small so early layers barely
                move the points, as in the reference EGNN.
        """
        super().__init__()
        width = mlp_hidden or hidden
        self.edge_in_i = nn.Linear(hidden, width)
        self.edge_in_j = nn.Linear(hidden, width, bias=False)
        self.edge_in_e = nn.Linear(1 + edge_dim, width, bias=False)
        self.edge_rest = nn.Sequential(
            nn.LayerNorm(width),
            nn.SiLU(),
            nn.Linear(width, hidden),
            nn.LayerNorm(hidden),
            nn.SiLU(),
        )
        self.phi_x = mlp([hidden, width, 1])
        nn.init.xavier_uniform_(self.phi_x[-1].weight, gain=coord_gain)
        nn.init.zeros_(self.phi_x[-1].bias)
        self.coord_tanh = coord_tanh
        self.phi_h = mlp([2 * hidden, width, hidden])

    def forward(
        self,
        h: torch.Tensor,
        x: torch.Tensor,
        e: torch.Tensor,
        node_mask: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Update node features and coordinates.

        Args:
            h: ``(B, N, hidden)`` invariant node features.
            x: ``(B, N, 3)`` coordinates.
            e: ``(B, N, N, edge_dim)`` invariant edge features.
            node_mask: ``(B, N)`` bool, False on padded nodes.

        Returns:
            ``(h, x)`` of the same shapes; padded nodes keep their input values.
        """
        rel = x[..., :, None, :] - x[..., None, :, :]  # (B, N, N, 3): x_i - x_j
        d2 = (rel * rel).sum(-1, keepdim=True)
        edge = torch.cat([d2, e], dim=-1)
        pre = self.edge_in_i(h)[..., :, None, :] + self.edge_in_j(h)[..., None, :, :]
        m = self.edge_rest(pre + self.edge_in_e(edge))
        pairs = pair_mask(node_mask).to(h.dtype)[..., None]  # (B, N, N, 1)
        m = m * pairs
        w = self.phi_x(m)
        if self.coord_tanh:
            w = torch.tanh(w)
        count = (pairs.sum(dim=-2)).clamp(min=1.0)  # (B, N, 1): n_i - 1
        dx = (rel * w * pairs).sum(dim=-2) / count
        valid = node_mask[..., None].to(h.dtype)
        x = x + dx * valid
        h = h + self.phi_h(torch.cat([h, m.sum(dim=-2)], dim=-1)) * valid
        return h, x


class EGNN(nn.Module):
    """A stack of :class:`EGNNLayer` with an input embedding: ``GNN_enc``/``GNN_prior``/``GNN_dec``.

    Input node features are embedded to ``hidden``; coordinates pass through the layers
    untouched by any MLP, so equivariance holds for the whole stack.
    """

    def __init__(
        self,
        node_dim: int,
        edge_dim: int,
        hidden: int = 128,
        num_layers: int = 5,
        mlp_hidden: int | None = None,
        coord_tanh: bool = False,
        coord_gain: float = 1e-3,
    ):
        """Args:
        node_dim: width of the input node features.
        edge_dim: width of the edge features.
        hidden: node feature and message width inside the stack (output width too).
        num_layers: number of EGNN layers (the dissertation uses five).
        mlp_hidden: width of the hidden layers of the layer MLPs (default ``hidden``).
        coord_tanh: bound each coordinate step with tanh.
        coord_gain: init gain of every layer's coordinate weight ``phi_x`` (see
            :class:`EGNNLayer`).
        """
        super().__init__()
        self.hidden = hidden
        self.embed = nn.Linear(node_dim, hidden)
        self.layers = nn.ModuleList(
            EGNNLayer(hidden, edge_dim, mlp_hidden, coord_tanh=coord_tanh, coord_gain=coord_gain)
            for _ in range(num_layers)
        )

    def forward(
        self, h: torch.Tensor, x: torch.Tensor, e: torch.Tensor, node_mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Run all layers; shapes as :meth:`EGNNLayer.forward`, ``h`` in is ``(B, N, node_dim)``."""
        h = self.embed(h)
        for layer in self.layers:
            h, x = layer(h, x, e, node_mask)
        return h, x
