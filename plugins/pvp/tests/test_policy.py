"""The BC policy (section 5.3.3): its ResNet18, frame stacking, normalisation and heads.

Trained on synthetic tensors: a learnable image -> action mapping (the loss falls and the
low-noise action matches), and a bimodal target on which the mixture finds a mode while the
Gaussian head averages the two.
"""

from __future__ import annotations

import lightning as L
import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader, Dataset

from robossl.checkpoints import load_weights, write_checkpoint
from robossl.errors import ConfigError
from robossl.evaluation import model_state
from robossl.validation import check_kwargs
from robossl_pvp.policy import (
    ACTION_DIM,
    BCPolicy,
    FrameStack,
    GaussianHead,
    MixtureHead,
    stack_frames,
)
from robossl_pvp.resnet import ResNet18

SIZE = 64
# Per-dimension scales like eq. 5.4's: centimetres, a few degrees, the gripper 0/1.
SCALE = torch.tensor([0.01, 0.01, 0.01, 0.05, 0.05, 0.05, 1.0])
TINY = dict(width=8, hidden=[64], lr=1e-3)


def n_params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def test_resnet18_has_torchvisions_parameter_count_with_a_12_channel_stem():
    # torchvision resnet18 (3 channels, 1000 classes): 11,689,512 parameters. Its 7x7 stem
    # has 3 * 64 * 49 = 9,408 weights; 12 channels have 37,632 (+28,224). The fc layer is
    # 512 * 1000 + 1000 = 513,000, which the policy replaces by its MLP.
    assert n_params(ResNet18(3, 64, num_classes=1000)) == 11_689_512
    assert n_params(ResNet18(12, 64, num_classes=1000)) == 11_689_512 + 28_224
    net = ResNet18(12, 64)
    assert n_params(net) == 11_689_512 + 28_224 - 513_000
    with torch.no_grad():
        assert net.eval()(torch.rand(2, 12, 128, 128)).shape == (2, 512)


def test_stack_frames_orders_oldest_first_and_pads_the_episode_start():
    frames = [np.full((4, 4, 3), v, np.uint8) for v in (10, 20, 30, 40, 50)]
    first = stack_frames(frames[:1])
    assert first.shape == (12, 4, 4) and first.dtype == torch.float32
    assert torch.allclose(first, torch.full((12, 4, 4), 10 / 255))
    stacked = stack_frames(frames)  # the last four: 20, 30, 40, 50
    assert stacked[::3, 0, 0].mul(255).round().tolist() == [20, 30, 40, 50]
    history = FrameStack()
    for frame in frames[:2]:
        out = history.push(frame)
    assert out[::3, 0, 0].mul(255).round().tolist() == [10, 10, 10, 20]


def test_normalisation_maps_the_training_range_to_unit_interval_and_back():
    policy = BCPolicy(**TINY)
    low, high = -SCALE, SCALE.clone()
    high[6], low[6], low[0], high[0] = 1.0, 0.0, 0.02, 0.02  # gripper 0/1, a constant dim
    policy.set_action_stats(low, high)
    actions = low + (high - low) * torch.rand(16, ACTION_DIM)
    unit = policy.normalize(actions)
    assert unit.abs().max() <= 1.0
    assert torch.equal(unit[:, 0], torch.zeros(16))
    assert policy.normalize(torch.stack([low, high]))[:, 1:].abs().sub(1).abs().max() < 1e-6
    assert torch.allclose(policy.denormalize(unit), actions, atol=1e-6)
    with pytest.raises(ConfigError, match="low <= high"):
        policy.set_action_stats(high, low)


def test_act_without_action_statistics_is_a_clear_error():
    with pytest.raises(ConfigError, match="no action statistics"):
        BCPolicy(**TINY).act(torch.rand(12, SIZE, SIZE))


class Demos(Dataset):
    def __init__(self, frames: torch.Tensor, actions: torch.Tensor):
        self.frames, self.actions = frames, actions

    def __len__(self) -> int:
        return len(self.actions)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {"frames": self.frames[i], "action": self.actions[i]}


class SyntheticDemos(L.LightningDataModule):
    """Batches in pvp.demos' layout, with the action range from the training actions."""

    def __init__(self, frames: torch.Tensor, actions: torch.Tensor, batch_size: int = 32):
        super().__init__()
        self.data, self.batch_size = Demos(frames, actions), batch_size

    def action_stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        return self.data.actions.min(0).values, self.data.actions.max(0).values

    def train_dataloader(self):
        return DataLoader(self.data, self.batch_size, shuffle=True)

    def val_dataloader(self):
        return DataLoader(self.data, self.batch_size)


def learnable(n: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Channel i < 7 of every frame is uniformly ``u_i`` (plus noise); the action is
    ``u`` mapped onto SCALE (the gripper rounded to 0/1)."""
    u = torch.rand(n, ACTION_DIM, generator=gen)
    u[:, 6] = u[:, 6].round()
    frames = torch.rand(n, 12, SIZE, SIZE, generator=gen) * 0.1
    frames[:, :ACTION_DIM] += 0.9 * u[:, :, None, None]
    return frames, (2 * u - 1) * SCALE


def fit(policy: BCPolicy, data: SyntheticDemos, epochs: int) -> L.Trainer:
    trainer = L.Trainer(
        max_epochs=epochs,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        num_sanity_val_steps=0,
    )
    trainer.fit(policy, data)
    return trainer


@pytest.mark.parametrize("head", ["gaussian", "gmm"])
def test_policy_learns_a_synthetic_image_to_action_mapping(head):
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    frames, actions = learnable(256, gen)
    data = SyntheticDemos(frames, actions)
    policy = BCPolicy(head=head, **TINY)
    before = policy_loss(policy, data)  # before training: stats set by hand for this one
    trainer = fit(policy, data, epochs=8)
    assert {"train/loss", "val/loss", "val/action_mse"} <= set(trainer.callback_metrics)
    assert policy.action_low.tolist() == data.action_stats()[0].tolist()
    after = policy_loss(policy, data)
    assert after < before - (0.1 if head == "gaussian" else 3.0)
    test_frames, test_actions = learnable(64, gen)
    error = (policy.act(test_frames) - test_actions) / SCALE
    # The untrained policy's zero action is off by 0.5 on average, a random mapping by 0.67.
    assert error.abs().mean() < 0.35


def policy_loss(policy: BCPolicy, data: SyntheticDemos) -> float:
    policy.set_action_stats(*data.action_stats())
    with torch.no_grad(), model_state(policy, train=False):
        return policy.loss(data.data.frames, data.data.actions).item()


def test_crop_reads_random_windows_in_training_and_the_centre_when_acting():
    policy = BCPolicy(crop=4, **TINY)
    frames = torch.arange(2 * 12 * SIZE * SIZE, dtype=torch.float32).reshape(2, 12, SIZE, SIZE)
    with model_state(policy, train=False):
        centre = policy._window(frames)
    assert centre.shape[-2:] == (SIZE - 4, SIZE - 4)
    assert torch.equal(centre, frames[..., 2 : SIZE - 2, 2 : SIZE - 2])
    torch.manual_seed(0)
    with model_state(policy, train=True):
        windows = {policy._window(frames)[0, 0, 0, 0].item() for _ in range(20)}
    assert len(windows) > 3  # windows move in training
    policy.set_action_stats(-torch.ones(ACTION_DIM), torch.ones(ACTION_DIM))
    assert policy.act(frames[0]).shape == (ACTION_DIM,)
    with pytest.raises(ConfigError, match="model.crop=99 leaves nothing"):
        BCPolicy(crop=99, **TINY).features(frames)


def test_mixture_head_picks_a_mode_of_a_bimodal_target_where_the_gaussian_averages():
    """Two valid placements for one observation (x at -0.8 or +0.8, the other dimensions
    noisy): the MSE-trained mean sits between them, the mixture's most likely mode on one of
    them. The heads read a fixed feature vector, so this measures the action representation
    alone (Bishop 1994, section 5.4.2's hypothesis)."""
    gen = torch.Generator().manual_seed(1)
    h = torch.randn(1, 16, generator=gen).expand(512, 16)
    target = 0.1 * torch.randn(512, ACTION_DIM, generator=gen)
    target[:, 0] = 0.8 * (torch.randint(0, 2, (512,), generator=gen) * 2 - 1)
    distance = {}
    torch.manual_seed(0)
    for head in (GaussianHead(16, ACTION_DIM), MixtureHead(16, ACTION_DIM, 5, 1e-4)):
        optimiser = torch.optim.Adam(head.parameters(), lr=3e-3)
        for _ in range(300):
            optimiser.zero_grad()
            head.loss(h, target).backward()
            optimiser.step()
        with torch.no_grad():
            x = head.mode(h[:1])[0, 0]
        distance[type(head).__name__] = (x.abs() - 0.8).abs().item()  # to the nearest mode
    assert distance["GaussianHead"] > 0.6
    assert distance["MixtureHead"] < 0.1


def test_checkpoint_reloads_without_data_and_acts_the_same(tmp_path):
    policy = BCPolicy(head="gmm", **TINY)
    policy.set_action_stats(-SCALE, SCALE)
    path = tmp_path / "policy.ckpt"
    write_checkpoint(
        {"state_dict": policy.state_dict(), "hyper_parameters": dict(policy.hparams)}, path
    )
    reloaded = BCPolicy(head="gmm", **TINY)
    load_weights(reloaded, path)
    frames = torch.rand(3, 12, SIZE, SIZE)
    assert torch.equal(reloaded.eval().act(frames), policy.eval().act(frames))


def test_checkpoint_of_another_model_is_one_config_error(tmp_path):
    gaussian = tmp_path / "gaussian.ckpt"
    write_checkpoint({"state_dict": BCPolicy(head="gaussian", **TINY).state_dict()}, gaussian)
    other = tmp_path / "resnet.ckpt"
    write_checkpoint({"state_dict": ResNet18(12, 8, num_classes=10).state_dict()}, other)
    for path in (gaussian, other):
        with pytest.raises(ConfigError, match="does not fit BCPolicy") as info:
            load_weights(BCPolicy(head="gmm", **TINY), path)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("key", "value"), [("head", "mixture"), ("num_modes", 0), ("min_std", -1.0), ("hidden", [0])]
)
def test_bad_arguments_name_the_key(key, value):
    with pytest.raises(ConfigError, match=f"model.{key}"):
        check_kwargs(BCPolicy, {key: value}, "model")
