"""Multimodal SLV model (section 3.6): tiny real fits per modality set, robust inference, errors."""

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader, Dataset

from robossl.errors import ConfigError
from robossl.validation import check_kwargs
from robossl_ssm.latent import LatentSSM
from robossl_ssm.multimodal import MODALITY_SETS, MultimodalSSM


class Pushes(Dataset):
    """A blob moved by planar velocity commands with proprio/force windows per frame."""

    def __init__(self, n: int, length: int, seed: int = 0):
        g = torch.Generator().manual_seed(seed)
        self.action = torch.randn(n, length, 2, generator=g)
        pos = torch.zeros(n, length, 2)
        pos[:, 0] = torch.rand(n, 2, generator=g) - 0.5
        for t in range(1, length):
            pos[:, t] = (pos[:, t - 1] + 0.1 * self.action[:, t - 1]).clamp(-1, 1)
        grid = torch.arange(64.0)
        cx, cy = 32 + 20 * pos[..., 0], 32 + 20 * pos[..., 1]
        gx = torch.exp(-((grid - cx[..., None]) ** 2) / 32)
        gy = torch.exp(-((grid - cy[..., None]) ** 2) / 32)
        self.image = (gy[..., :, None] * gx[..., None, :])[:, :, None].float()
        ramp = torch.linspace(0, 1, 32)[None, None, :, None]
        vel = self.action[:, :, None, :] * 0.1
        self.proprio = torch.cat(
            [
                pos[:, :, None] + ramp * vel,
                vel.expand(-1, -1, 32, -1),
                torch.zeros(n, length, 32, 2),
            ],
            -1,
        )
        self.force_torque = 100 * torch.randn(n, length, 32, 6, generator=g) * 0.01
        self.state = pos

    def __len__(self):
        return len(self.action)

    def __getitem__(self, i):
        keys = ("image", "action", "proprio", "force_torque", "state")
        return {k: getattr(self, k)[i] for k in keys}


def _model(modalities):
    return MultimodalSSM(modalities=modalities, dim_z=4, num_bases=3, hidden_size=16, lr=2e-3)


def _negative_elbo(model, batch):
    torch.manual_seed(7)
    with torch.no_grad():
        return float(-model.elbo(batch)["elbo"].mean())


@pytest.mark.parametrize("modalities", ["V", "VHP", "VHP-C"])
def test_fit_lowers_the_negative_elbo(modalities, tmp_path):
    torch.manual_seed(0)
    data = Pushes(12, 6)
    model = _model(modalities)
    batch = next(iter(DataLoader(data, batch_size=12)))
    before = _negative_elbo(model, batch)
    trainer = L.Trainer(
        max_epochs=3,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=tmp_path,
    )
    trainer.fit(model, DataLoader(data, batch_size=6, shuffle=True), DataLoader(data, 6))
    assert _negative_elbo(model, batch) < before
    assert torch.isfinite(torch.tensor(trainer.callback_metrics["val/loss"].item()))


@pytest.mark.parametrize("modalities", sorted(MODALITY_SETS))
def test_blank_and_nan_inputs_never_crash(modalities):
    torch.manual_seed(0)
    batch = next(iter(DataLoader(Pushes(3, 8), batch_size=3)))
    batch["image"][:, 1] = 0.0
    batch["image"][:, 2] = float("nan")
    batch["force_torque"][:, 3] = float("nan")
    model = _model(modalities)
    out = model.predict(batch, 4, 4)
    assert out.images.shape == (3, 4, 1, 64, 64) and torch.isfinite(out.images).all()
    assert torch.isfinite(out.filtered).all() and torch.isfinite(model.latents(batch)).all()
    assert torch.isfinite(model.elbo(batch)["elbo"]).all()


def test_mismatched_modalities_give_clear_errors():
    batch = next(iter(DataLoader(Pushes(2, 6), batch_size=2)))
    model = _model("VHP")
    short = dict(batch, proprio=batch["proprio"][:, :5])
    with pytest.raises(ConfigError, match="disagree"):
        model.elbo(short)
    slow = dict(batch, force_torque=batch["force_torque"][:, :, :16])
    with pytest.raises(ConfigError, match="rate"):
        model.elbo(slow)
    missing = {k: v for k, v in batch.items() if k != "proprio"}
    with pytest.raises(ConfigError, match="proprio"):
        model.elbo(missing)
    with pytest.raises(ConfigError, match="action_dim"):
        model.elbo(dict(batch, action=batch["action"][..., :1]))


@pytest.mark.parametrize(
    "change, key",
    [
        ({"modalities": "VX"}, "model.modalities"),
        ({"window_length": 30}, "multiple of 8"),
        ({"lr": float("nan")}, "model.lr=nan"),
        ({"kl_warmup_steps": -5}, "model.kl_warmup_steps"),
    ],
)
def test_bad_model_config_is_a_config_error_before_building(change, key):
    with pytest.raises(ConfigError, match=key):
        check_kwargs(MultimodalSSM, change, "model")


def test_the_multimodal_model_offers_no_weighting():
    batch = next(iter(DataLoader(Pushes(2, 6), batch_size=2)))
    model = _model("V")
    assert isinstance(model, LatentSSM) and model.weightings == ()
    with pytest.raises(ConfigError, match="offers: none"):
        model.predict(batch, 3, 2, weighting="homoscedastic")
