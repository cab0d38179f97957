"""The authors' formulation of GGIK's message passing, for benchmarks to run beside ours.

Their release passes messages on edge lists (PyG style: gather both ends of every edge,
concatenate, run the edge MLP, scatter-add into the receiving node). ``scatter_egnn`` does
that with the weights of one of our dense :class:`~robossl_ggik.egnn.EGNN` stacks, so the
two formulations compute the same function and their times compare like for like.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from robossl_ggik.egnn import EGNN, pair_mask


def scatter_egnn(net: EGNN, h, x, e, node_mask):
    """The EGNN stack of ``net`` on an edge list (messages j -> i) with ``index_add_``.

    Shapes as :meth:`EGNN.forward`; padded nodes have no edges and keep their inputs.
    """
    b, n = node_mask.shape
    ib, ii, ij = pair_mask(node_mask).nonzero(as_tuple=True)
    dst, src = ib * n + ii, ib * n + ij
    h = net.embed(h).reshape(b * n, -1)
    x = x.reshape(b * n, 3).clone()
    e = e[ib, ii, ij]
    valid = node_mask.reshape(-1, 1).to(h.dtype)
    count = x.new_zeros(b * n, 1).index_add_(0, dst, x.new_ones(len(dst), 1)).clamp(min=1)
    for layer in net.layers:
        rel = x[dst] - x[src]
        edge = torch.cat([(rel * rel).sum(-1, keepdim=True), e], dim=-1)
        # One linear map of the concatenation [h_i, h_j, edge] per edge, as in their release
        # (ours splits it so the node terms are computed once per node).
        weight = torch.cat(
            [layer.edge_in_i.weight, layer.edge_in_j.weight, layer.edge_in_e.weight], dim=1
        )
        pre = F.linear(torch.cat([h[dst], h[src], edge], dim=-1), weight, layer.edge_in_i.bias)
        m = layer.edge_rest(pre)
        w = layer.phi_x(m)
        if layer.coord_tanh:
            w = torch.tanh(w)
        dx = torch.zeros_like(x).index_add_(0, dst, rel * w) / count
        agg = m.new_zeros(b * n, m.shape[-1]).index_add_(0, dst, m)
        x = x + dx * valid
        h = h + layer.phi_h(torch.cat([h, agg], dim=-1)) * valid
    return h.reshape(b, n, -1), x.reshape(b, n, 3)


class ScatterEGNN(nn.Module):
    """Drop-in for a dense ``EGNN`` (same weights, same call) that runs ``scatter_egnn``."""

    def __init__(self, net: EGNN):
        super().__init__()
        self.net = net

    def forward(self, h, x, e, node_mask):
        return scatter_egnn(self.net, h, x, e, node_mask)
