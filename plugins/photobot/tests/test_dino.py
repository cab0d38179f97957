"""DINO self-distillation: the loss falls over a few steps and the teacher follows the student."""

import copy
import math

import mujoco
import numpy as np
import pytest
import torch

from robossl_photobot.dino import (
    DinoLoss,
    DinoTrainer,
    _collapse_stats,
    _jitter_colour,
    multi_crop,
    train_dino,
)
from robossl_photobot.vit import build_vit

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


@pytest.mark.slow
def test_loss_falls_and_the_teacher_is_an_ema_of_the_student():
    images = _renders()
    torch.manual_seed(0)
    trainer = DinoTrainer(build_vit("tiny"), local_crops=2, seed=0)
    start = copy.deepcopy(trainer.teacher.state_dict())
    data = torch.from_numpy(images).permute(0, 3, 1, 2).float() / 255
    for _ in range(25):
        trainer.step(data)
    history = trainer.history["loss"]
    assert np.mean(history[-5:]) < history[0] - 0.3, history
    moved = [k for k, v in trainer.teacher.state_dict().items() if not torch.equal(v, start[k])]
    assert len(moved) == len(start)
    student = dict(trainer.student.named_parameters())
    for name, value in trainer.teacher.named_parameters():
        assert not value.requires_grad
        assert not torch.equal(value, student[name])  # lags behind the student


def test_train_dino_returns_the_teacher_backbone_in_eval_mode():
    model, history = train_dino(_renders(4), 2, batch_size=4, local_crops=1)
    assert not model.training and [len(v) for v in history.values()] == [2, 2, 2]
    with torch.no_grad():
        assert model(torch.zeros(1, 3, 64, 64)).shape == (1, 96)


def test_schedules_warm_up_then_decay_and_the_momentum_rises_to_one():
    trainer = DinoTrainer(build_vit("tiny"), lr=1e-3, momentum=0.99, total_steps=100)
    lrs, momenta = zip(*(trainer.schedule(step) for step in range(100)), strict=True)
    assert lrs[0] == pytest.approx(1e-4) and lrs[9] == pytest.approx(1e-3)  # 10 % warm-up
    assert all(a >= b for a, b in zip(lrs[9:], lrs[10:], strict=False))
    assert lrs[-1] == pytest.approx(1e-5)
    assert momenta[0] == pytest.approx(0.99) and momenta[-1] == pytest.approx(1.0)
    assert DinoTrainer(build_vit("tiny"), lr=1e-3).schedule(50) == (1e-3, 0.996)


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
    out = _jitter_colour(grey, gen, hue=1.0)
    assert torch.allclose(out[:, 0], out[:, 1], atol=1e-5)  # no chroma to turn
    red = torch.zeros(32, 3, 4, 4)
    red[:, 0] = 0.8
    hues = _jitter_colour(red, gen, hue=1.0)[:, :, 0, 0]
    assert (hues.argmax(1) != 0).sum() >= 8  # many crops are no longer red
    kept = _jitter_colour(red, gen)[:, :, 0, 0]  # hue=0: red, or grey, never another hue
    assert (kept[:, 0] >= kept[:, 1:].max(1).values - 1e-6).all()
