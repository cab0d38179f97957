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
        ({"window_length": 0}, "model.window_length"),
        ({"initial_var": 0.0}, "model.initial_var"),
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


def _weight_normed(module) -> bool:
    return hasattr(module, "parametrizations") and "weight" in module.parametrizations


def test_weight_norm_covers_every_layer_but_the_gru():
    """Section 3.8: weight normalisation on all layers, the mixing layer and the transition's
    log-variance head included, and on nothing inside the GRU."""
    model = MultimodalSSM(modalities="VHP", dim_z=4, num_bases=3, hidden_size=16)
    nn = torch.nn
    kinds = (nn.Linear, nn.Conv1d, nn.Conv2d, nn.ConvTranspose1d, nn.ConvTranspose2d)
    layers = [m for m in model.modules() if isinstance(m, kinds)]
    assert len(layers) > 10 and all(_weight_normed(m) for m in layers)
    assert _weight_normed(model.dynamics.weights) and _weight_normed(model.dynamics.logvar)
    assert not _weight_normed(model.dynamics.cell)
    plain = MultimodalSSM(modalities="VHP", dim_z=4, num_bases=3, hidden_size=16, weight_norm=False)
    assert not any(_weight_normed(m) for m in plain.modules())


def test_old_checkpoints_rebuild_with_the_transition_left_unnormalised():
    """``transition_weight_norm=false`` is the layout saved before the mixing layer and the
    log-variance head were normalised: all else normalised, those two plain."""
    old = MultimodalSSM(
        modalities="VHP", dim_z=4, num_bases=3, hidden_size=16, transition_weight_norm=False
    )
    assert not _weight_normed(old.dynamics.weights) and not _weight_normed(old.dynamics.logvar)
    assert "dynamics.weights.weight" in old.state_dict()
    convs = [m for m in old.modules() if isinstance(m, torch.nn.Conv2d)]
    assert convs and all(_weight_normed(m) for m in convs)


def test_the_first_prior_is_vague():
    """p(z_1) = N(0, initial_var I) (section 3.3: high uncertainty): with a vaguer prior the
    first posterior follows the image expert more closely, and the KL of step 1 changes."""
    batch = next(iter(DataLoader(Pushes(2, 4), batch_size=2)))
    torch.manual_seed(0)
    model = _model("V")
    with torch.no_grad():
        experts, mask, _ = model.experts(batch)
        vague = model._filter(experts, mask, batch["action"], sample=False)
        model.hparams.initial_var = 1.0
        unit = model._filter(experts, mask, batch["action"], sample=False)
    expert_mean = experts[0].mean[:, 0]
    gap = lambda out: float((out["mean"][:, 0] - expert_mean).abs().mean())  # noqa: E731
    assert gap(vague) < gap(unit)
    assert not torch.allclose(vague["kl"][:, 0], unit["kl"][:, 0])


def test_windows_of_the_mit_layout_train():
    """The MIT data: 10 samples per frame, proprioception 2 channels, force-torque 3."""
    g = torch.Generator().manual_seed(0)
    batch = {
        "image": torch.rand(2, 5, 1, 64, 64, generator=g),
        "action": torch.randn(2, 5, 2, generator=g),
        "proprio": torch.randn(2, 5, 10, 2, generator=g),
        "force_torque": torch.randn(2, 5, 10, 3, generator=g),
    }
    model = MultimodalSSM(
        modalities="VHP",
        dim_z=4,
        num_bases=3,
        hidden_size=16,
        window_length=10,
        proprio_channels=2,
        force_torque_channels=3,
    )
    assert model.window_decoder(torch.zeros(2, 5, 4)).shape == (2, 5, 10, 5)
    loss = -model.elbo(batch)["elbo"].mean()
    loss.backward()
    assert torch.isfinite(loss)
    with pytest.raises(ConfigError, match="force_torque_channels=3"):
        model.elbo(dict(batch, force_torque=torch.zeros(2, 5, 10, 6)))
