"""The action-metric term: zero for latents as far apart as the commands, scale-free, masked
(training the structured model with it: test_structured.py)."""

import math

import torch

from robossl_ssm.action_metric import ActionMetric


def _commanded_path(actions: torch.Tensor, scale: float) -> torch.Tensor:
    """Latents on a line through the commanded displacements, ``scale`` units per unit."""
    path = scale * actions.cumsum(1)
    return torch.cat([torch.zeros_like(path[:, :1]), path[:, :-1]], 1)  # z_t after u_{<t}


def test_latents_as_far_apart_as_the_commands_cost_nothing_and_others_do():
    torch.manual_seed(0)
    actions = torch.randn(3, 8, 1)
    observed = torch.ones(3, 8, dtype=torch.bool)
    term = ActionMetric()
    with torch.no_grad():
        term.log_scale.fill_(math.log(2.0))
    on_path = _commanded_path(actions, 2.0)
    assert term(on_path, actions, observed, 3).abs().max() < 1e-6
    shuffled = on_path[:, torch.randperm(8)]
    assert (term(shuffled, actions, observed, 3) > 1e-2).all()


def test_the_term_ignores_the_latents_units():
    torch.manual_seed(1)
    actions, means = torch.randn(2, 6, 2), torch.randn(2, 6, 4)
    observed = torch.ones(2, 6, dtype=torch.bool)
    small, large = ActionMetric(), ActionMetric()
    with torch.no_grad():
        large.log_scale.fill_(math.log(5.0))
    assert torch.allclose(
        small(means, actions, observed, 2), large(5 * means, actions, observed, 2)
    )


def test_pairs_with_an_unobserved_frame_do_not_count():
    torch.manual_seed(2)
    actions = torch.randn(1, 8, 1)
    means = _commanded_path(actions, 1.0)
    observed = torch.ones(1, 8, dtype=torch.bool)
    means[0, 4], observed[0, 4] = 100.0, False
    with torch.no_grad():
        assert float(ActionMetric()(means, actions, observed, 3)) < 1e-6
