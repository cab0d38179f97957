"""Algorithm 1: batched sampling, joint recovery, and best-M selection by pose error."""

import pytest
import torch

from robossl.errors import ConfigError
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import sample_configurations, sample_solutions
from robossl_robots import kinematics as kin


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return GGIK(hidden=16, num_layers=2).eval()


def test_sample_solutions_shapes_and_sorting(model, panda, generator):
    goals = panda.fk(panda.sample(3, generator))
    sol = sample_solutions(model, panda, goals, num_samples=10, keep=4, generator=generator)
    assert sol.q.shape == (3, 4, 7)
    assert sol.pos_err.shape == sol.rot_err.shape == (3, 4)
    assert (sol.pose_err.diff(dim=-1) >= 0).all()
    # the reported errors are those of the returned configurations
    pos, rot = kin.pose_error(panda.fk(sol.q), goals[:, None])
    torch.testing.assert_close(sol.pos_err, pos)
    torch.testing.assert_close(sol.rot_err, rot)


def test_one_batched_pass_covers_all_goals_and_samples(model, panda, generator):
    goals = panda.fk(panda.sample(2, generator))
    q = sample_configurations(model, panda, goals, num_samples=6, generator=generator)
    assert q.shape == (2, 6, 7)
    assert torch.isfinite(q).all()


def test_bad_counts_are_named(model, panda, generator):
    goals = panda.fk(panda.sample(1, generator))
    with pytest.raises(ConfigError, match="keep"):
        sample_solutions(model, panda, goals, num_samples=4, keep=5)
    with pytest.raises(ConfigError, match="num_samples=0"):
        sample_solutions(model, panda, goals, num_samples=0, keep=1)
