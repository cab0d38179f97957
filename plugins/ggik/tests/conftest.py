"""Shared fixtures of the GGIK tests: seeded generators and the robots of chapter 4."""

import pytest
import torch

from robossl_robots import robots


@pytest.fixture
def generator() -> torch.Generator:
    return torch.Generator().manual_seed(0)


@pytest.fixture(params=robots.names())
def any_robot(request) -> robots.Robot:
    """Each of the five commercial robots in turn."""
    return robots.get(request.param)


@pytest.fixture
def panda() -> robots.Robot:
    return robots.get("panda")
