"""Strict E(3) equivariance of the dense EGNN (dissertation section 4.5, Eq. 4.9)."""

import pytest
import torch

from robossl_ggik.egnn import EGNN, pair_mask


def _orthogonal(generator: torch.Generator, reflect: bool) -> torch.Tensor:
    q, _ = torch.linalg.qr(torch.randn(3, 3, generator=generator, dtype=torch.float64))
    if (torch.linalg.det(q) < 0) != reflect:
        q = q @ torch.diag(torch.tensor([1.0, 1.0, -1.0], dtype=torch.float64))
    return q


def _inputs(generator: torch.Generator, b: int = 3, n: int = 9):
    h = torch.randn(b, n, 5, generator=generator, dtype=torch.float64)
    x = torch.randn(b, n, 3, generator=generator, dtype=torch.float64)
    e = (x[:, :, None] - x[:, None]).norm(dim=-1, keepdim=True)  # invariant edge features
    mask = torch.ones(b, n, dtype=torch.bool)
    mask[1, -3:] = False  # a padded graph in the batch
    return h, x, e, mask


@pytest.mark.parametrize("mlp_hidden", [None, 48])
@pytest.mark.parametrize("reflect", [False, True])
def test_egnn_is_e3_equivariant(reflect: bool, mlp_hidden: int | None):
    gen = torch.Generator().manual_seed(0)
    net = EGNN(node_dim=5, edge_dim=1, hidden=32, num_layers=4, mlp_hidden=mlp_hidden).double()
    # Larger coordinate steps than the tiny default init, so the test sees real motion.
    for layer in net.layers:
        torch.nn.init.normal_(layer.phi_x[-1].weight, std=0.3)
    h, x, e, mask = _inputs(gen)
    rot = _orthogonal(gen, reflect)
    shift = torch.randn(3, generator=gen, dtype=torch.float64)

    h1, x1 = net(h, x, e, mask)
    h2, x2 = net(h, x @ rot.T + shift, e, mask)

    moved = (x1 - x)[mask].abs().max()
    assert moved > 1e-2, "the coordinates barely moved; the test would be vacuous"
    torch.testing.assert_close(x2[mask], (x1 @ rot.T + shift)[mask], atol=1e-6, rtol=0)
    torch.testing.assert_close(h2[mask], h1[mask], atol=1e-6, rtol=0)


def test_padded_nodes_do_not_influence_valid_ones():
    gen = torch.Generator().manual_seed(1)
    net = EGNN(node_dim=5, edge_dim=1, hidden=16, num_layers=2).double()
    h, x, e, mask = _inputs(gen)
    h1, x1 = net(h, x, e, mask)
    x_noise = x.clone()
    x_noise[1, -3:] += 100.0  # garbage in padded slots
    h2, x2 = net(h, x_noise, e, mask)
    torch.testing.assert_close(x2[mask], x1[mask], atol=1e-9, rtol=0)
    torch.testing.assert_close(h2[mask], h1[mask], atol=1e-9, rtol=0)


def test_pair_mask_excludes_self_and_padding():
    mask = torch.tensor([[True, True, False]])
    pm = pair_mask(mask)
    assert pm.tolist() == [[[False, True, False], [True, False, False], [False, False, False]]]
