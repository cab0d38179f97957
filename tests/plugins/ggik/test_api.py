"""The public ``robossl_ggik.solve``: checkpoints, shapes, refinement and input errors."""

import pytest
import torch

import robossl_ggik
from robossl.errors import ConfigError
from robossl_ggik import robots
from robossl_ggik.api import load_model, save_shipped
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


def test_checkpoint_loads_weights_only_and_roundtrips(ckpt):
    data = torch.load(ckpt, weights_only=True)
    assert set(data) == {"hyper_parameters", "state_dict"}
    model = load_model(ckpt)
    assert model.hparams.hidden == 16


def test_refine_polishes_samples(ckpt, panda, generator):
    goals = panda.fk(panda.sample(2, generator))
    raw = robossl_ggik.solve(
        panda,
        goals,
        num_samples=16,
        keep=8,
        checkpoint=ckpt,
        generator=torch.Generator().manual_seed(0),
    )
    fine = robossl_ggik.solve(
        panda,
        goals,
        num_samples=16,
        keep=8,
        refine=True,
        checkpoint=ckpt,
        refine_iters=100,
        generator=torch.Generator().manual_seed(0),
    )
    # an untrained model seeds poorly; the local solver must still cut the error by 10x
    assert (fine.pose_err[:, 0] < 0.1 * raw.pose_err[:, 0]).all()
    assert (fine.pose_err.diff(dim=-1) >= 0).all()


def test_shipped_model_lookup_falls_back_to_multi_robot(ckpt, tmp_path, monkeypatch, generator):
    monkeypatch.setenv("ROBOSSL_DATA", str(tmp_path))
    kuka = robots.get("kuka")
    goals = kuka.fk(kuka.sample(1, generator))
    with pytest.raises(ConfigError, match="no GGIK checkpoint for robot 'kuka'"):
        robossl_ggik.solve(kuka, goals, num_samples=2, keep=1)
    (tmp_path / "ggik").mkdir()
    (tmp_path / "ggik" / "multi_robot.ckpt").write_bytes(ckpt.read_bytes())
    res = robossl_ggik.solve(kuka, goals, num_samples=2, keep=1)
    assert res.q.shape == (1, 1, 7)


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
