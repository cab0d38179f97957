"""Product of Gaussian experts (section 3.6) against independent computations."""

import numpy as np
import pytest
import torch

from robossl_ssm.experts import gaussian_kl, product_of_experts
from robossl_ssm.networks import Gaussian


def _gauss(mean, var):
    t = lambda x: torch.tensor(x, dtype=torch.float64)  # noqa: E731
    return Gaussian(t(mean), torch.log(t(var)))


def test_product_matches_numerical_product_of_densities():
    """Multiply the densities on a grid, renormalise, read off mean and variance."""
    means, variances = [0.3, -1.2, 2.0], [0.5, 2.0, 1.3]
    experts = [_gauss([m], [v]) for m, v in zip(means, variances, strict=True)]
    prod = product_of_experts(experts)
    x = np.linspace(-10, 10, 200001)
    log_density = sum(-0.5 * (x - m) ** 2 / v for m, v in zip(means, variances, strict=True))
    p = np.exp(log_density - log_density.max())
    p /= np.trapezoid(p, x)
    mean = np.trapezoid(x * p, x)
    var = np.trapezoid((x - mean) ** 2 * p, x)
    assert prod.mean.item() == pytest.approx(mean, abs=1e-6)
    assert prod.var.item() == pytest.approx(var, rel=1e-6)


def test_product_is_elementwise_closed_form_and_sharper():
    torch.manual_seed(0)
    a = Gaussian(torch.randn(5, 4, dtype=torch.float64), torch.randn(5, 4, dtype=torch.float64))
    b = Gaussian(torch.randn(5, 4, dtype=torch.float64), torch.randn(5, 4, dtype=torch.float64))
    prod = product_of_experts([a, b])
    precision = 1 / a.var + 1 / b.var
    torch.testing.assert_close(prod.var, 1 / precision)
    torch.testing.assert_close(prod.mean, (a.mean / a.var + b.mean / b.var) / precision)
    assert (prod.var < torch.minimum(a.var, b.var)).all()


def test_masked_expert_is_ignored():
    prior = _gauss([0.0, 0.0], [1.0, 1.0])
    expert = _gauss([5.0, 5.0], [0.1, 0.1])
    mask = torch.tensor([[True, True], [False, True]])
    # each expert is a batch of two 1-D Gaussians; the mask (E=2, batch=2) drops the second
    # expert for the first entry only
    prod = product_of_experts(
        [
            Gaussian(prior.mean[:, None], prior.logvar[:, None]),
            Gaussian(expert.mean[:, None], expert.logvar[:, None]),
        ],
        mask=mask,
    )
    assert prod.mean[0].item() == pytest.approx(0.0)
    assert prod.var[0].item() == pytest.approx(1.0)
    assert prod.mean[1].item() == pytest.approx(5.0 / 0.1 / (1 + 1 / 0.1))


def test_kl_matches_torch_distributions():
    torch.manual_seed(1)
    q = Gaussian(torch.randn(3, 6), torch.randn(3, 6))
    p = Gaussian(torch.randn(3, 6), torch.randn(3, 6))
    ref = torch.distributions.kl_divergence(
        torch.distributions.Normal(q.mean, q.var.sqrt()),
        torch.distributions.Normal(p.mean, p.var.sqrt()),
    ).sum(-1)
    torch.testing.assert_close(gaussian_kl(q, p), ref)


def test_bad_experts_raise_clear_errors():
    with pytest.raises(ValueError, match="at least one"):
        product_of_experts([])
    with pytest.raises(ValueError, match="share one shape"):
        product_of_experts([_gauss([0.0], [1.0]), _gauss([0.0, 1.0], [1.0, 1.0])])
