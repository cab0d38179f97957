"""DINO self-distillation: the loss falls over a few steps and the teacher follows the student."""

import copy
import math

import lightning as L
import mujoco
import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from robossl.errors import ConfigError
from robossl_photobot.dino import (
    DinoLoss,
    _collapse_stats,
    jitter_colour,
    learning_rate,
    multi_crop,
    teacher_momentum,
)
from robossl_photobot.dino_model import DinoModel

_XML = """
<mujoco>
  <visual><global offwidth="64" offheight="64"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.9 0.8 0.6" rgb2="0.3 0.3 0.4"
             width="32" height="32"/>
    <material name="grid" texture="grid" texrepeat="4 4"/>
  </asset>
  <worldbody>
    <light pos="0 0 3"/>
    <geom type="plane" size="2 2 0.1" material="grid"/>
    <geom type="box" pos="0.1 0 0.1" size="0.1 0.1 0.1" rgba="0.8 0.1 0.1 1"/>
    <geom type="sphere" pos="-0.2 0.1 0.08" size="0.08" rgba="0.1 0.7 0.2 1"/>
    <camera name="c" mode="targetbody" target="world" pos="0.8 -0.8 0.7"/>
  </worldbody>
</mujoco>"""


def _renders(n=8) -> np.ndarray:
    """``n`` 64 px renders of a small scene from cameras around it."""
    model = mujoco.MjModel.from_xml_string(_XML)
    data = mujoco.MjData(model)
    images = []
    with mujoco.Renderer(model, 64, 64) as renderer:
        for angle in np.linspace(0, 2 * np.pi, n, endpoint=False):
            model.cam_pos[0] = [0.9 * np.cos(angle), 0.9 * np.sin(angle), 0.7]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="c")
            images.append(renderer.render().copy())
    return np.stack(images)


def test_multi_crop_sizes_and_normalisation():
    crops = multi_crop(torch.rand(3, 3, 64, 64), torch.Generator().manual_seed(0), 48, 24, 3)
    assert [c.shape for c in crops] == [(3, 3, 48, 48)] * 2 + [(3, 3, 24, 24)] * 3
    assert not torch.equal(crops[0], crops[1])


def test_centering_follows_the_teacher_mean():
    loss = DinoLoss(4, center_momentum=0.5)
    teacher = [torch.tensor([[1.0, 0.0, 0.0, 0.0]]), torch.tensor([[3.0, 0.0, 0.0, 0.0]])]
    student = [torch.zeros(1, 4)] * 3
    loss(student, teacher)  # first call: centre = the batch mean
    assert torch.allclose(loss.center, torch.tensor([[2.0, 0, 0, 0]]))
    value = loss(student, [torch.zeros(1, 4)] * 2)
    assert torch.allclose(loss.center, torch.tensor([[1.0, 0, 0, 0]]))
    assert float(value) > math.log(4) - 1e-6  # a uniform student is never below log K


class _Losses(L.Callback):
    def __init__(self):
        self.losses = []

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        self.losses.append(float(outputs["loss"]))


@pytest.mark.slow
def test_loss_falls_and_the_teacher_is_an_ema_of_the_student():
    images = torch.from_numpy(_renders()).permute(0, 3, 1, 2).float() / 255
    torch.manual_seed(0)
    model = DinoModel(local_crops=2, seed=0)
    start = copy.deepcopy(model.teacher.state_dict())
    losses = _Losses()
    L.Trainer(
        max_steps=25,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[losses],
    ).fit(model, DataLoader(images, batch_size=len(images)))
    assert np.mean(losses.losses[-5:]) < losses.losses[0] - 0.3, losses.losses
    moved = [k for k, v in model.teacher.state_dict().items() if not torch.equal(v, start[k])]
    assert len(moved) == len(start)
    student = dict(model.student.named_parameters())
    for name, value in model.teacher.named_parameters():
        assert not value.requires_grad
        assert not torch.equal(value, student[name])  # lags behind the student


def test_schedules_warm_up_then_decay_and_the_momentum_rises_to_one():
    lrs = [learning_rate(step, 100, 1e-3, 0.1) for step in range(100)]
    assert lrs[0] == pytest.approx(1e-4) and lrs[9] == pytest.approx(1e-3)  # 10 % warm-up
    assert all(a >= b for a, b in zip(lrs[9:], lrs[10:], strict=False))
    assert lrs[-1] == pytest.approx(1e-5)
    momenta = [teacher_momentum(step, 100, 0.99) for step in range(100)]
    assert momenta[0] == pytest.approx(0.99) and momenta[-1] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"variant": "huge"}, "model.variant"),
        ({"momentum": 1.0}, "model.momentum"),
        ({"teacher_temp": 0.0}, "model.teacher_temp"),
        ({"hue": 1.5}, "model.hue"),
        ({"local_scale": (0.5, 0.2)}, "model.local_scale"),
    ],
)
def test_bad_options_name_their_key(kwargs, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        DinoModel(**kwargs)


def test_collapse_stats_tell_a_uniform_from_a_constant_from_a_healthy_teacher():
    uniform = torch.full((8, 16), 1 / 16)
    constant = torch.nn.functional.one_hot(torch.zeros(8, dtype=torch.long), 16).float()
    healthy = torch.nn.functional.one_hot(torch.arange(8), 16).float()
    assert _collapse_stats(uniform) == pytest.approx((math.log(16), 16.0))
    assert _collapse_stats(constant) == pytest.approx((0.0, 1.0))
    assert _collapse_stats(healthy) == pytest.approx((0.0, 8.0))


def test_colour_jitter_turns_hue_but_keeps_grey_grey():
    gen = torch.Generator().manual_seed(0)
    grey = torch.full((32, 3, 4, 4), 0.5)
    out = jitter_colour(grey, gen, hue=1.0)
    assert torch.allclose(out[:, 0], out[:, 1], atol=1e-5)  # no chroma to turn
    red = torch.zeros(32, 3, 4, 4)
    red[:, 0] = 0.8
    hues = jitter_colour(red, gen, hue=1.0)[:, :, 0, 0]
    assert (hues.argmax(1) != 0).sum() >= 8  # many crops are no longer red
    kept = jitter_colour(red, gen)[:, :, 0, 0]  # hue=0: red, or grey, never another hue
    assert (kept[:, 0] >= kept[:, 1:].max(1).values - 1e-6).all()
