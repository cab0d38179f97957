"""IK problem data sets: one robot, several, random robots; limits, goals, cache."""

import math

import pytest
import torch

from robossl.errors import ConfigError
from robossl_ggik import graph
from robossl_ggik.dataset import IKProblems
from robossl_robots import robots


def test_single_robot_samples_inside_limits_and_goals_match_fk():
    dm = IKProblems(robots="panda", num_train=200, num_val=50, batch_size=32, seed=1)
    dm.setup()
    panda = robots.get("panda")
    q = dm.data["q"]
    assert q.shape == (250, 7)
    assert panda.within_limits(q).all()
    idx, goals = dm.problems("val")
    assert idx.tolist() == list(range(200, 250)) and goals.shape == (50, 4, 4)
    torch.testing.assert_close(goals, panda.fk(q[200:]))
    batch = next(iter(dm.train_dataloader()))
    assert batch["pos"].shape == (32, graph.num_nodes(7), 3)
    assert batch["pos"].dtype == torch.float32


def test_robot_list_is_spread_evenly_and_padded():
    dm = IKProblems(robots=["ur10", "panda"], num_train=100, num_val=0, seed=0)
    dm.setup()
    counts = torch.bincount(dm.data["robot"])
    assert counts.tolist() == [50, 50]
    g = dm.graphs(torch.arange(100))
    ur10 = dm.data["robot"] == 0
    assert (g["node_mask"][ur10].sum(-1) == graph.num_nodes(6)).all()
    assert (g["node_mask"][~ur10].sum(-1) == graph.num_nodes(7)).all()
    # the end-effector node of every problem sits at its FK position
    _, goals = dm.problems("train")
    ee = 2 * g["dof"] + 2
    pn = g["pos"][torch.arange(100), ee]
    torch.testing.assert_close(pn.double(), goals[:, :3, 3], atol=1e-5, rtol=0)


def test_random_robots_are_new_per_problem():
    dm = IKProblems(robots="random", random_dof=[6, 7], num_train=64, num_val=0, seed=2)
    dm.setup()
    assert set(dm.data["dof"].tolist()) == {6, 7}
    tables = torch.cat([dm.data["a"], dm.data["d"]], dim=-1)
    assert torch.unique(tables, dim=0).shape[0] == 64
    g = dm.graphs(torch.arange(64))
    assert torch.isfinite(g["dist"]).all()


def test_cache_builds_once_and_reloads_identically(tmp_path):
    kwargs = dict(robots="kuka", num_train=40, num_val=10, seed=5, cache_dir=str(tmp_path))
    a = IKProblems(**kwargs)
    a.prepare_data()
    a.setup()
    entries = list(tmp_path.glob("ggik-ik-problems-*/"))
    assert len(entries) == 1
    b = IKProblems(**kwargs)
    b.setup()
    torch.testing.assert_close(a.data["q"], b.data["q"])
    c = IKProblems(**{**kwargs, "seed": 6})
    c.setup()
    assert len(list(tmp_path.glob("ggik-ik-problems-*/"))) == 2
    assert not torch.equal(a.data["q"], c.data["q"])


def test_zeros_written_into_the_cached_problems_are_seen_and_the_entry_rebuilt(tmp_path):
    # The probe of issue 18: 4 KiB of zeros inside problems.pt keeps its size and still
    # unpickles, so only a check of the content can see it.
    kwargs = dict(robots="kuka", num_train=200, num_val=50, seed=5, cache_dir=str(tmp_path))
    fresh = IKProblems(**kwargs)
    fresh.setup()
    (problems,) = tmp_path.glob("ggik-ik-problems-*/problems.pt")
    size = problems.stat().st_size
    with problems.open("r+b") as f:
        f.seek(size // 2)
        f.write(bytes(4096))
    assert problems.stat().st_size == size
    again = IKProblems(**kwargs)
    again.setup()
    for key, value in fresh.data.items():
        torch.testing.assert_close(again.data[key], value, rtol=0, atol=0)
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_evaluators_read_held_out_goals_and_sampling_limits():
    dm = IKProblems(robots=["ur10", "panda"], num_train=8, num_val=6, joint_limits=False, seed=0)
    goals = dm.held_out_goals("panda", 10)  # generates on first use
    idx, every = dm.problems("val")
    torch.testing.assert_close(goals, every[dm.data["robot"][idx] == 1])
    assert dm.held_out_goals("panda", 1).shape == (1, 4, 4)
    assert dm.held_out_goals("kuka", 10) is None  # not one of its robots
    panda = robots.get("panda")
    assert (dm.sampling_robot(panda).upper == math.pi).all()  # drawn on the whole circle
    assert IKProblems(robots="panda", num_train=1, num_val=0).sampling_robot(panda) is panda
    assert [r.name for r in dm.robots] == ["ur10", "panda"]
    assert IKProblems(robots="random", num_train=1, num_val=0).robots == []


def test_bad_config_is_named():
    with pytest.raises(ConfigError, match="unknown robot"):
        IKProblems(robots="r2d2")
    with pytest.raises(ConfigError, match="num_train"):
        IKProblems(num_train=0)
    with pytest.raises(ConfigError, match="random_dof"):
        IKProblems(robots="random", random_dof=[])
