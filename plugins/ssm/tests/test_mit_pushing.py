"""The MIT pushing data loader, on small push files written here in the published format."""

import zipfile

import h5py
import numpy as np
import pytest
import torch

from robossl.build import build
from robossl.errors import ConfigError
from robossl_ssm.mit_pushing import PushRecord, episode_from_push, render_frame
from robossl_ssm.multimodal import MultimodalSSM

# A push with exact linear motion on three clocks (so resampling must reproduce it exactly):
# tip from x = 0.10 at 250 Hz, object 6 cm ahead of it at 100 Hz, force at 500 Hz.
TIP_V, YAW_RATE = 0.05, 0.2


def _streams(duration: float, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t_tip = np.arange(0.0, duration, 1 / 250)
    t_obj = np.arange(0.01, duration, 1 / 100)
    t_ft = np.arange(0.002, duration, 1 / 500)
    tip = np.c_[t_tip, 0.10 + TIP_V * t_tip, np.full_like(t_tip, -0.02), np.zeros_like(t_tip)]
    obj = np.c_[t_obj, 0.16 + TIP_V * t_obj, np.full_like(t_obj, -0.02), 0.1 + YAW_RATE * t_obj]
    ft = np.c_[t_ft, 1.0 + t_ft, np.full_like(t_ft, -0.5), 0.01 * t_ft]
    tip = np.r_[tip, tip[5:6]]  # a repeated row, as the recordings have
    obj = obj[rng.permutation(len(obj))]  # out of order
    return {"tip_pose": tip, "object_pose": obj, "ft_wrench": ft}


def _name(surface, shape, v=10):
    return f"motion_surface={surface}_shape={shape}_a=0_v={v}_i=0.000_s=0.000_t=0.000.h5"


def _write(path, streams):
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        for key, rows in streams.items():
            f.create_dataset(key, data=rows)


@pytest.fixture
def root(tmp_path):
    """Two plain pushes (one of another object), two zipped, one too short for 8 frames."""
    data = tmp_path / "pushdata"
    _write(data / "abs" / "ellip1" / _name("abs", "ellip1"), _streams(4.0, 0))
    _write(data / "abs" / "rect1" / _name("abs", "rect1"), _streams(4.0, 1))
    _write(data / "abs" / "ellip1" / _name("abs", "ellip1", v=20), _streams(0.3, 2))
    members = tmp_path / "members"
    for i, v in enumerate((50, 100)):
        _write(members / _name("delrin", "ellip2", v), _streams(3.0, 10 + i))
    archive = data / "delrin" / "ellip2" / "ellip2_h5.zip"
    archive.parent.mkdir(parents=True)
    with zipfile.ZipFile(archive, "w") as z:
        for f in sorted(members.iterdir()):
            z.write(f, f"ellip2_h5/{f.name}")
    return data


def _datamodule(root, tmp_path, **change):
    node = {
        "name": "ssm.mit_pushing",
        "root": None if root is None else str(root),
        "surfaces": ["abs", "delrin"],
        "shapes": ["ellip1", "ellip2"],
        "episode_length": 8,
        "val_fraction": 0.34,
        "batch_size": 2,
        **change,
    }
    return build("dataset", node, "dataset", {"cache_dir": str(tmp_path / "cache"), "seed": 0})


def test_an_episode_resamples_the_three_clocks_exactly():
    push = PushRecord("p", "abs", "ellip1", _streams(2.0))
    ep = episode_from_push(push, 8, 10, 18.0, 64, 0.4)  # no rng: the earliest crop
    t0 = 0.01 + 9 / 180  # shared clock starts with the object's; 9 samples precede frame 1
    frame_dt = 10 / 180
    assert ep["image"].shape == (8, 64, 64) and ep["image"].dtype == np.uint8
    np.testing.assert_allclose(ep["action"], [[TIP_V * frame_dt, 0.0]] * 8, atol=1e-12)
    # object relative to its pose at the first frame: x grows, y stays, yaw turns
    j = np.arange(8)
    np.testing.assert_allclose(ep["state"][:, 0], TIP_V * frame_dt * j, atol=1e-12)
    np.testing.assert_allclose(ep["state"][:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(ep["state"][:, 2], YAW_RATE * frame_dt * j, atol=1e-9)
    # windows: the 10 samples up to each frame; the tip stays 6 cm behind the object
    assert ep["proprio"].shape == (8, 10, 2) and ep["force_torque"].shape == (8, 10, 3)
    np.testing.assert_allclose(ep["proprio"][:, -1, 0], -0.06 + TIP_V * frame_dt * j, atol=1e-12)
    np.testing.assert_allclose(np.diff(ep["proprio"][0, :, 0]), TIP_V / 180, atol=1e-12)
    np.testing.assert_allclose(ep["force_torque"][:, -1, 0], 1.0 + t0 + frame_dt * j, atol=1e-9)
    np.testing.assert_allclose(ep["force_torque"][:, :, 1], -0.5)
    # the plate sits at the view's centre at frame 1, the tip 6 cm to its left (pixel 22)
    first = ep["image"][0]
    assert first[32, 32] == round(0.9 * 255) and first[2, 2] == round(0.15 * 255)
    assert first[31:33, 22].max() > first[2, 2] + 40
    assert (
        episode_from_push(PushRecord("q", "abs", "ellip1", _streams(0.3)), 8, 10, 18, 64, 0.4)
        is None
    )


def test_render_frame_draws_the_outline_at_its_pose():
    box = render_frame("rect3", np.array([0.0, 0.0, np.pi / 2]), np.array([1.0, 1.0]), 64, 0.4)
    # rect3 is 13.5 x 9 cm; turned by 90 degrees it is 9 cm wide and 13.5 cm tall
    row, col = box[32] > 128, box[:, 32] > 128
    assert abs(int(row.sum()) - round(0.09 / 0.4 * 64)) <= 1
    assert abs(int(col.sum()) - round(0.135 / 0.4 * 64)) <= 1


def test_the_datamodule_reads_plain_and_zipped_pushes(root, tmp_path):
    dm = _datamodule(root, tmp_path)
    dm.setup()
    assert dm.meta["skipped"] == 1 and len(dm.meta["pushes"]) == 3
    assert any(".zip:" in name for name in dm.meta["pushes"])
    assert not any("rect1" in name for name in dm.meta["pushes"])
    assert dm.state_names == ["object_x", "object_y", "object_yaw"] and dm.action_dim == 2
    assert len(dm.train_index) == 2 and len(dm.val_index) == 1
    batch = next(dm.train_batches(1))
    assert batch["image"].shape == (2, 8, 1, 64, 64) and float(batch["image"].max()) <= 1.0
    assert batch["proprio"].shape == (2, 8, 10, 2) and batch["force_torque"].shape == (2, 8, 10, 3)
    # random crops: the two zipped pushes start at different times, the data are seeded
    again = _datamodule(root, tmp_path / "other")
    again.setup()
    np.testing.assert_array_equal(np.asarray(dm.arrays["proprio"]), again.arrays["proprio"])
    # the multimodal model of experiment=ssm/mit_pushing trains on it
    model = MultimodalSSM(
        modalities="VHP",
        dim_z=4,
        num_bases=3,
        hidden_size=16,
        window_length=10,
        proprio_channels=2,
        force_torque_channels=3,
        force_torque_scale=1.0,
    )
    loss = -model.elbo(batch)["elbo"].mean()
    loss.backward()
    assert torch.isfinite(loss)


def test_min_translation_and_max_episodes_select(root, tmp_path):
    far = _datamodule(root, tmp_path, min_translation=1.0)
    with pytest.raises(ConfigError, match="min_translation"):
        far.setup()
    two = _datamodule(root, tmp_path, max_episodes=2, val_fraction=0.5)
    two.setup()
    assert len(two.meta["pushes"]) == 2


def test_bad_data_gives_one_clear_error(root, tmp_path):
    with pytest.raises(ConfigError, match="dataset.root"):
        _datamodule(None, tmp_path)
    with pytest.raises(ConfigError, match="not a folder"):
        _datamodule(tmp_path / "nowhere", tmp_path).setup()
    with pytest.raises(ConfigError, match="holds no push file"):
        _datamodule(root, tmp_path, surfaces=["plywood"]).setup()
    with pytest.raises(ConfigError, match="no outline known"):
        _datamodule(root, tmp_path, shapes=["butter"])
    broken = tmp_path / "broken"
    streams = _streams(2.0)
    del streams["ft_wrench"]
    _write(broken / _name("abs", "ellip1"), streams)
    with pytest.raises(ConfigError, match="lacks \\['ft_wrench'\\]"):
        _datamodule(broken, tmp_path).setup()
