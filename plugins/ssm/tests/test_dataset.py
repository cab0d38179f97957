"""Rollout collection in worker processes, the dataset cache, batches, and seeded corruptions."""

import numpy as np
import pytest
import torch

from robossl.build import build
from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec
from robossl_ssm.corruptions import corrupt
from robossl_ssm.dataset import RolloutDataModule, check_modalities
from robossl_ssm.simulators.pendulum import make_pendulum
from robossl_ssm.simulators.pushing import make_pushing
from robossl_ssm.simulators.rollouts import collect_rollouts

PENDULUM = SimulatorSpec.of(make_pendulum, action_repeat=3)


def _entries(cache_dir):
    return [p for p in cache_dir.glob("ssm-rollouts-*") if p.is_dir()]


def _files(cache_dir):
    """Modification times of every file of every entry (lock files excluded)."""
    return {p: p.stat().st_mtime_ns for e in _entries(cache_dir) for p in e.rglob("*")}


@pytest.mark.slow
def test_two_workers_collect_cache_and_serve_batches(tmp_path):
    kwargs = dict(
        simulator=PENDULUM,
        cache_dir=str(tmp_path),
        seed=4,
        num_episodes=5,
        episode_length=3,
        batch_size=2,
        num_workers=2,
        val_fraction=0.2,
    )
    dm = RolloutDataModule(**kwargs)
    dm.prepare_data()
    dm.setup()
    built = _files(tmp_path)
    assert len(_entries(tmp_path)) == 1
    assert len(dm.train_index) == 4 and len(dm.val_index) == 1
    assert dm.action_dim == 1 and dm.image_shape == (1, 64, 64)
    assert dm.state_names == ["angle", "angular_velocity"]
    batch = next(iter(dm.train_dataloader()))
    assert batch["image"].shape == (2, 3, 1, 64, 64) and batch["image"].dtype == torch.float32
    assert batch["image"].min() >= 0 and batch["image"].max() <= 1 and batch["image"].std() > 0
    assert batch["action"].shape == (2, 3, 1) and batch["state"].shape == (2, 3, 2)
    assert (batch["action"].abs() <= 1).all()  # clipped to the action spec
    # Second time: a cache hit (nothing rewritten) with identical data.
    again = RolloutDataModule(**kwargs)
    again.prepare_data()
    again.setup()
    assert _files(tmp_path) == built
    np.testing.assert_array_equal(again.arrays["image"], dm.arrays["image"])
    # A collection in this process reproduces the workers' episodes exactly.
    local = collect_rollouts(PENDULUM, 5, 3, seed=4, num_workers=0, progress=False)
    np.testing.assert_array_equal(local["image"], dm.arrays["image"])
    np.testing.assert_allclose(local["action"], dm.arrays["action"], rtol=1e-6)
    # Another seed is another data set (another cache entry).
    other = RolloutDataModule(**{**kwargs, "seed": 5, "num_workers": 0})
    other.setup()
    assert len(_entries(tmp_path)) == 2
    assert not np.array_equal(other.arrays["image"], dm.arrays["image"])


def test_pushing_rollouts_carry_windows_and_train_crops(tmp_path):
    sim = SimulatorSpec.of(make_pushing, substeps=8)
    dm = RolloutDataModule(
        simulator=sim,
        cache_dir=str(tmp_path),
        num_episodes=3,
        episode_length=4,
        batch_size=3,
        num_workers=0,
        train_window=2,
        action_mean=[0.5, 0.0],
        window=8,
        val_fraction=0.34,
    )
    batch = next(iter(dm.train_dataloader()))
    assert batch["image"].shape == (2, 2, 1, 64, 64)
    assert batch["proprio"].shape == (2, 2, 8, 6) and batch["force_torque"].shape == (2, 2, 8, 6)
    assert dm.modalities == ["force_torque", "image", "proprio"]
    val = next(iter(dm.val_dataloader()))
    assert val["image"].shape[1] == 4  # held-out episodes are served whole


def test_window_rate_mismatch_is_a_config_error(tmp_path):
    sim = SimulatorSpec.of(make_pushing, substeps=4)
    dm = RolloutDataModule(
        simulator=sim,
        cache_dir=str(tmp_path),
        num_episodes=2,
        episode_length=2,
        num_workers=0,
        window=32,
        val_fraction=0.5,
    )
    with pytest.raises(ConfigError, match="samples per frame"):
        dm.prepare_data()
    assert not _entries(tmp_path)  # nothing half-written is kept


def test_check_modalities_names_the_mismatch():
    arrays = {"image": np.zeros((2, 5, 8, 8)), "action": np.zeros((2, 4, 2))}
    with pytest.raises(ConfigError, match="disagree in \\(episodes, steps\\)"):
        check_modalities(arrays)
    arrays = {
        "image": np.zeros((2, 5, 8, 8)),
        "proprio": np.zeros((2, 5, 32, 6)),
        "force_torque": np.zeros((2, 5, 30, 6)),
    }
    with pytest.raises(ConfigError, match="samples per frame"):
        check_modalities(arrays)


@pytest.mark.parametrize(
    "change, key",
    [
        ({"batch_size": 0}, "dataset.batch_size=0"),
        ({"val_fraction": 1.5}, "dataset.val_fraction"),
        ({"num_episodes": 1}, "dataset.num_episodes"),
        ({"action_std": -1.0}, "dataset.action_std"),
        ({"action_mean": [0.1, float("nan")]}, "dataset.action_mean"),
        ({"num_workers": -1}, "dataset.num_workers"),
        ({"bach_size": 4}, "Did you mean `dataset.batch_size`"),
    ],
)
def test_bad_dataset_config_is_a_config_error_before_building(tmp_path, change, key):
    node = {"name": "ssm.rollouts", "num_episodes": 4, "episode_length": 4, **change}
    available = {"simulator": PENDULUM, "cache_dir": str(tmp_path), "seed": 0}
    with pytest.raises(ConfigError, match=key):
        build("dataset", node, "dataset", available)


@pytest.mark.parametrize(
    "change, key",
    [
        ({"simulator": None}, "needs a simulator"),
        ({"train_window": 20}, "train_window"),
        ({"val_fraction": 0.9, "num_episodes": 2}, "leaves no episode"),
    ],
)
def test_relations_between_dataset_arguments_are_checked(tmp_path, change, key):
    kwargs = dict(simulator=PENDULUM, cache_dir=str(tmp_path), num_episodes=4, episode_length=4)
    with pytest.raises(ConfigError, match=key):
        RolloutDataModule(**{**kwargs, **change})


def test_policy_of_wrong_action_size_fails_before_collecting(tmp_path):
    dm = RolloutDataModule(
        simulator=PENDULUM,
        cache_dir=str(tmp_path),
        num_episodes=4,
        episode_length=2,
        action_mean=[0.1, 0.2, 0.3],
        num_workers=2,
    )
    with pytest.raises(ConfigError, match="action_mean"):
        dm.prepare_data()


def _images(seed=0):
    return torch.rand(3, 6, 1, 16, 16, generator=torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("kind, level", [("noise", 0.2), ("occlusion", 0.25), ("dropped", 0.5)])
def test_corruptions_are_seeded(kind, level):
    x = _images()
    a = corrupt(x, kind, level, torch.Generator().manual_seed(1))
    b = corrupt(x, kind, level, torch.Generator().manual_seed(1))
    c = corrupt(x, kind, level, torch.Generator().manual_seed(2))
    torch.testing.assert_close(a, b)
    assert not torch.equal(a, c)
    assert not torch.equal(a, x) and a.shape == x.shape
    assert torch.equal(x, _images())  # the input is never modified


def test_corruption_amounts():
    x = torch.full((4, 50, 1, 20, 20), 0.5)
    g = torch.Generator().manual_seed(0)
    noisy = corrupt(x, "noise", 0.1, g)
    assert abs((noisy - x).std().item() - 0.1) < 0.005
    occluded, mask = corrupt(x, "occlusion", 0.25, g, fill=0.0, return_mask=True)
    assert mask.all()
    np.testing.assert_allclose((occluded == 0).float().mean((2, 3, 4)).numpy(), 0.25)
    dropped, mask = corrupt(x, "dropped", 0.3, g, fill=float("nan"), return_mask=True)
    assert abs(mask.float().mean().item() - 0.3) < 0.06
    assert torch.isnan(dropped[mask]).all() and not torch.isnan(dropped[~mask]).any()


def test_corruption_only_touches_the_chosen_frames_and_checks_its_arguments():
    x = _images()
    out, mask = corrupt(
        x, "occlusion", 0.3, torch.Generator().manual_seed(0), frames=[1, 3], return_mask=True
    )
    assert mask[:, [1, 3]].all() and not mask[:, [0, 2, 4, 5]].any()
    torch.testing.assert_close(out[:, [0, 2, 4, 5]], x[:, [0, 2, 4, 5]])
    with pytest.raises(ConfigError, match="kind"):
        corrupt(x, "blur", 0.1)
    with pytest.raises(ConfigError, match="level"):
        corrupt(x, "dropped", 1.5)
    with pytest.raises(ConfigError, match="outside"):
        corrupt(x, "noise", 0.1, frames=[6])


def test_random_pushing_policy_moves_the_plate_in_most_episodes():
    arrays = collect_rollouts(
        make_pushing, 6, 10, seed=0, action_mean=[0.5, 0.0], num_workers=0, progress=False
    )
    moved = np.linalg.norm(arrays["state"][:, -1, :2] - arrays["state"][:, 0, :2], axis=-1)
    assert (moved > 0.01).mean() >= 0.5
    assert np.abs(arrays["force_torque"][..., :2]).max() > 0.1  # contacts reach the wrist


def test_several_occluding_boxes_cover_about_the_requested_area():
    x = torch.ones(2, 40, 1, 32, 32)
    out = corrupt(x, "occlusion", 0.3, torch.Generator().manual_seed(0), boxes=3)
    covered = (out == 0).float().mean((2, 3, 4))
    assert covered.max() <= 0.31 and covered.mean() > 0.2  # overlaps only ever reduce it
    with pytest.raises(ConfigError, match="boxes"):
        corrupt(x, "occlusion", 0.3, boxes=0)


def test_bad_simulator_config_fails_before_any_worker_starts():
    """The spec checks its keywords (and a variant's) when made, so no worker sees them."""
    with pytest.raises(ConfigError, match="action_repeat"):
        SimulatorSpec.of(make_pendulum, action_repeat=0)
    with pytest.raises(ConfigError, match="action_repeat"):
        PENDULUM.with_(action_repeat=0)
