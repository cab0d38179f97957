"""pytest fixtures of the chapter-4 robots, for the tests of every plugin that uses them.

A test folder's ``conftest.py`` imports the ones it needs (``from robossl_robots.testing
import panda``), so the robot library's tests and GGIK's share one definition.
"""

import pytest
import torch

from robossl_robots import robots

__all__ = ["any_robot", "generator", "panda"]


@pytest.fixture
def generator() -> torch.Generator:
    """A CPU generator seeded 0."""
    return torch.Generator().manual_seed(0)


@pytest.fixture(params=robots.names())
def any_robot(request) -> robots.Robot:
    """Each of the five commercial robots in turn."""
    return robots.get(request.param)


@pytest.fixture
def panda() -> robots.Robot:
    """The Franka Panda."""
    return robots.get("panda")
