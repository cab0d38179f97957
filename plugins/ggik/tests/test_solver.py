"""The public ``robossl_ggik.solve``: checkpoints, shapes, refinement and input errors."""

import pytest
import torch

import robossl_ggik
from robossl.errors import ConfigError
from robossl_ggik.checkpoints import save_shipped
from robossl_ggik.model import GGIK


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.ckpt"
    save_shipped(GGIK(hidden=16, num_layers=2), path)
    return path


def test_solve_shapes_and_sorted_errors(ckpt, panda, generator):
    goals = panda.fk(panda.sample(3, generator))
    res = robossl_ggik.solve("panda", goals, num_samples=8, keep=3, checkpoint=ckpt)
    assert res.q.shape == (3, 3, 7)
    assert res.pos_err.shape == res.rot_err.shape == (3, 3)
    assert (res.pose_err.diff(dim=-1) >= 0).all()


def test_refine_polishes_ggik_samples(ckpt, panda, generator):
    goals = panda.fk(panda.sample(2, generator))
    kwargs = dict(num_samples=16, keep=8, checkpoint=ckpt)
    raw = robossl_ggik.solve(panda, goals, generator=torch.Generator().manual_seed(0), **kwargs)
    fine = robossl_ggik.solve(
        panda,
        goals,
        refine=True,
        seeds="ggik",
        refine_iters=100,
        generator=torch.Generator().manual_seed(0),
        **kwargs,
    )
    # an untrained model seeds poorly; the local solver must still cut the error by 10x
    assert (fine.pose_err[:, 0] < 0.1 * raw.pose_err[:, 0]).all()
    assert (fine.pose_err.diff(dim=-1) >= 0).all()
    assert fine.q.dtype == torch.float64


def test_refine_from_random_seeds_solves_every_goal(panda, generator):
    """The default refine needs no model: random restarts until a goal has ``keep`` converged
    configurations ("each") or one ("any"); one random seed alone solves ~40 % of goals."""
    goals = panda.fk(panda.sample(16, generator))
    each = robossl_ggik.solve(panda, goals, keep=1, refine=True, generator=generator)
    anyone = robossl_ggik.solve(panda, goals, keep=3, refine=True, stop="any", generator=generator)
    assert each.q.shape == (16, 1, 7) and anyone.q.shape == (16, 3, 7)
    for res in (each, anyone):
        assert ((res.pos_err[:, 0] < 1e-4) & (res.rot_err[:, 0] < 1e-4)).all()
        assert panda.within_limits(res.q, tol=1e-6).all()
        assert (res.pose_err.diff(dim=-1) >= 0).all()
    many = robossl_ggik.solve(panda, goals[:3], keep=8, refine=True, generator=generator)
    assert ((many.pos_err < 1e-4) & (many.rot_err < 1e-4)).all()  # "each": 8 per goal
    assert (many.q[:, :1] - many.q[:, 1:]).abs().amax(-1).min() > 1e-3  # distinct ones
    with pytest.raises(ConfigError, match="does not exist"):
        robossl_ggik.solve(panda, goals, refine=True, checkpoint="/nonexistent.ckpt")


def test_a_model_samples_like_its_checkpoint(ckpt, panda, generator):
    """The evaluators pass their model; it must give what its checkpoint gives."""
    from robossl_ggik.checkpoints import load_model

    goals = panda.fk(panda.sample(2, generator))
    kwargs = dict(num_samples=6, keep=3, max_graphs=6)  # max_graphs: one goal per pass
    by_path = robossl_ggik.solve(
        panda, goals, checkpoint=ckpt, generator=torch.Generator().manual_seed(1), **kwargs
    )
    by_model = robossl_ggik.solve(
        panda, goals, model=load_model(ckpt), generator=torch.Generator().manual_seed(1), **kwargs
    )
    torch.testing.assert_close(by_path.q, by_model.q)
    with pytest.raises(ConfigError, match="not both"):
        robossl_ggik.solve(panda, goals, checkpoint=ckpt, model=load_model(ckpt))


def test_unreachable_goal_returns_best_effort(ckpt, panda):
    far = torch.eye(4, dtype=torch.float64)
    far[:3, 3] = torch.tensor([5.0, 0.0, 0.0])
    res = robossl_ggik.solve(panda, far, num_samples=4, keep=2, checkpoint=ckpt)
    assert res.q.shape == (1, 2, 7) and (res.pos_err > 3.0).all()


def test_bad_inputs_are_named(ckpt, panda):
    good = torch.eye(4, dtype=torch.float64)[None]
    with pytest.raises(ConfigError, match="goals"):
        robossl_ggik.solve(panda, torch.zeros(2, 3, 3), checkpoint=ckpt)
    nan = good.clone()
    nan[0, 0, 3] = float("nan")
    with pytest.raises(ConfigError, match="NaN"):
        robossl_ggik.solve(panda, nan, checkpoint=ckpt)
    skew = good.clone()
    skew[0, 0, 1] = 0.5
    with pytest.raises(ConfigError, match="goals"):
        robossl_ggik.solve(panda, skew, checkpoint=ckpt)
    with pytest.raises(ConfigError, match="keep"):
        robossl_ggik.solve(panda, good, num_samples=2, keep=3, checkpoint=ckpt)
    with pytest.raises(ConfigError, match="does not exist"):
        robossl_ggik.solve(panda, good, checkpoint="/nonexistent.ckpt")
    with pytest.raises(ConfigError, match="robot"):
        robossl_ggik.solve(42, good, checkpoint=ckpt)


@pytest.mark.slow
def test_refine_from_random_seeds_loads_no_networks():
    """Only sampling needs the model code (and Lightning): a fresh interpreter shows it."""
    import subprocess
    import sys

    code = (
        "import sys, robossl_ggik\n"
        "from robossl_robots import robots\n"
        "r = robots.get('panda')\n"
        "robossl_ggik.solve(r, r.fk(r.sample(2)), keep=2, refine=True)\n"
        "print('robossl_ggik.model' in sys.modules, 'lightning' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_a_model_that_is_not_ggik_is_named(panda):
    with pytest.raises(ConfigError, match="model must be"):
        robossl_ggik.solve(panda, torch.eye(4, dtype=torch.float64), model=42)
