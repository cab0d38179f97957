"""Structured SLV model (sections 3.4-3.5): tiny real fits, robust inference, clear errors."""

import lightning as L
import pytest
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from torch.utils.data import DataLoader, Dataset

from robossl.build import build
from robossl.errors import ConfigError
from robossl_ssm.latent import LatentSSM
from robossl_ssm.structured import StructuredSSM


class Blobs(Dataset):
    """A controlled 1-D point mass seen as a Gaussian blob in 64x64 frames."""

    def __init__(self, n: int, length: int, seed: int = 0):
        g = torch.Generator().manual_seed(seed)
        self.action = torch.randn(n, length, 1, generator=g)
        pos = torch.empty(n, length)
        pos[:, 0] = torch.rand(n, generator=g) * 2 - 1
        for t in range(1, length):
            pos[:, t] = (pos[:, t - 1] + 0.15 * self.action[:, t - 1, 0]).clamp(-1, 1)
        self.state = pos[..., None]
        grid = torch.arange(64.0)
        cx = 32 + 20 * pos
        img = (
            torch.exp(-((grid - cx[..., None]) ** 2) / 32)[..., None, :]
            * torch.exp(-((grid - 32) ** 2) / 32)[:, None]
        )
        self.image = img[:, :, None].float()

    def __len__(self):
        return len(self.action)

    def __getitem__(self, i):
        return {"image": self.image[i], "action": self.action[i], "state": self.state[i]}


def _trainer(tmp_path, epochs):
    return L.Trainer(
        max_epochs=epochs,
        accelerator="cpu",
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=tmp_path,
        callbacks=[ModelCheckpoint(tmp_path / "ckpt", monitor="val/loss", save_last=True)],
    )


def _negative_elbo(model, batch):
    torch.manual_seed(123)
    with torch.no_grad():
        return float(-model.elbo(batch["image"], batch["action"])["elbo"].mean())


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    torch.manual_seed(0)
    data = Blobs(16, 8)
    model = StructuredSSM(dim_a=2, dim_z=3, num_bases=4, hidden_size=16, lr=2e-3, window=6)
    batch = next(iter(DataLoader(data, batch_size=16)))
    before = _negative_elbo(model, batch)
    tmp = tmp_path_factory.mktemp("structured")
    trainer = _trainer(tmp, 5)
    trainer.fit(model, DataLoader(data, batch_size=8, shuffle=True), DataLoader(data, 8))
    model.calibrate(DataLoader(data, batch_size=8))  # what the runner's after_fit does
    return model, trainer, batch, before


def test_fit_lowers_the_negative_elbo(fitted):
    model, _, batch, before = fitted
    assert _negative_elbo(model, batch) < before


def _mean_error(model, data) -> float:
    """Lbar by hand: the mean reconstruction error over every frame of ``data``."""
    with torch.no_grad():
        images = data.image
        return float(model.reconstruction_error(images, model.encoder(images).mean).mean())


def test_after_fit_measures_lbar_over_every_training_frame():
    """Lbar_train (eq. 3.20) is the mean error over all training frames, here 20 one-episode
    batches (more than any sample of batches); it turns the heteroscedastic weighting on."""
    model = StructuredSSM(dim_a=2, dim_z=3, num_bases=2, hidden_size=8, window=4)
    data = Blobs(20, 4)
    assert model.weightings == ("homoscedastic",)
    model.after_fit(L.LightningDataModule.from_datasets(train_dataset=data, batch_size=1))
    assert float(model.reference_error) == pytest.approx(_mean_error(model, data), rel=1e-5)
    assert "heteroscedastic" in model.weightings


def _layers(model):
    kinds = (torch.nn.Linear, torch.nn.Conv2d, torch.nn.ConvTranspose2d)
    return [m for m in model.modules() if isinstance(m, kinds)]


def _weight_normed(module) -> bool:
    return hasattr(module, "parametrizations") and "weight" in module.parametrizations


def test_weight_norm_on_every_layer_but_the_gru():
    """Section 3.8: encoder, decoder and the transition's mixing layer; not the GRU."""
    model = StructuredSSM(num_bases=2, hidden_size=8, weight_norm=True)
    assert len(_layers(model)) == 12 and all(_weight_normed(m) for m in _layers(model))
    assert _weight_normed(model.dynamics.weights) and not _weight_normed(model.dynamics.cell)
    plain = StructuredSSM(num_bases=2, hidden_size=8)
    assert not any(_weight_normed(m) for m in plain.modules())


def test_gradient_clip_acts_on_the_transition_network_only():
    torch.manual_seed(0)
    data = Blobs(4, 5)
    model = StructuredSSM(num_bases=2, hidden_size=8, rnn_grad_clip=0.5, weight_norm=True)
    loss = -1e3 * model.elbo(data.image, data.action)["elbo"].mean()
    loss.backward()
    norm = lambda module: float(  # noqa: E731
        torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in module.parameters()]))
    )
    encoder_before, dynamics_before = norm(model.encoder), norm(model.dynamics)
    assert dynamics_before > 0.5 and encoder_before > 0.5
    model.on_before_optimizer_step(None)
    assert norm(model.dynamics) == pytest.approx(0.5, rel=1e-4)
    assert norm(model.encoder) == pytest.approx(encoder_before)


def test_blank_and_nan_frames_never_crash_and_are_downweighted(fitted):
    model, _, batch, _ = fitted
    images = batch["image"].clone()
    images[:, 1] = 0.0  # blank (dropped) frame
    images[:, 2] = float("nan")  # failed frame
    images[:, 3] = (images[:, 3] + 0.5 * torch.randn_like(images[:, 3])).clamp(0, 1)
    inf = model.infer(images, batch["action"], heteroscedastic=True)
    assert torch.isfinite(inf.result.smoothed_mean).all()
    assert not inf.observed[:, 2].any() and inf.observed[:, 0].all()
    clean_alpha = inf.alpha[:, [0, 4, 5]].mean()
    assert inf.alpha[:, 3].mean() < clean_alpha
    out = model.predict(batch, 4, 4, weighting="heteroscedastic", images=images)
    assert out.images.shape == (16, 4, 1, 64, 64) and torch.isfinite(out.images).all()
    homo = model.infer(images, batch["action"], heteroscedastic=False)
    assert torch.equal(homo.alpha, torch.ones_like(homo.alpha))


def test_prediction_shapes_and_control_interface(fitted):
    model, _, batch, _ = fitted
    belief = model.start_belief(batch["image"][:, :3], batch["action"][:, :2])
    belief = model.advance(belief, batch["action"][:, 2], batch["image"][:, 3])
    A, B, z = model.linearize_plan(belief, torch.zeros(16, 5, 1))
    assert A.shape == (16, 5, 3, 3) and B.shape == (16, 5, 3, 1) and z.shape == (16, 6, 3)


def test_bad_input_gives_clear_errors(fitted):
    model, _, batch, _ = fitted
    with pytest.raises(ConfigError, match="action_dim"):
        model.elbo(batch["image"], torch.zeros(16, 8, 2))
    with pytest.raises(ConfigError, match="sequence length"):
        model.elbo(batch["image"], batch["action"][:, :5])
    with pytest.raises(ConfigError, match="horizon"):
        model.predict(batch, 4, 10)
    with pytest.raises(ValueError, match="64"):
        model.infer(torch.zeros(2, 3, 1, 32, 32), torch.zeros(2, 3, 1))
    fresh = StructuredSSM(num_bases=2, hidden_size=8)
    with pytest.raises(ConfigError, match="Lbar"):
        fresh.infer(batch["image"], batch["action"], heteroscedastic=True)
    assert fresh.weightings == ("homoscedastic",) and "heteroscedastic" in model.weightings
    with pytest.raises(ConfigError, match="offers: homoscedastic"):
        fresh.predict(batch, 4, 4, weighting="heteroscedastic")


@pytest.mark.parametrize(
    "change, key",
    [
        ({"lr": float("nan")}, "model.lr=nan"),
        ({"dim_z": 0}, "model.dim_z=0"),
        ({"likelihood": "poisson"}, "model.likelihood"),
        ({"weight_norm": "sometimes"}, "model.weight_norm"),
        ({"rnn_grad_clip": 0.0}, "model.rnn_grad_clip"),
        ({"heteroscedastic": "sometimes"}, "model.heteroscedastic"),
        ({"action_metric_weight": -1.0}, "model.action_metric_weight"),
        ({"action_metric_offsets": 0}, "model.action_metric_offsets"),
    ],
)
def test_bad_model_config_is_a_config_error_before_building(change, key):
    with pytest.raises(ConfigError, match=key):
        build("model", {"name": "ssm.structured", **change}, "model", {})


def test_the_built_model_is_a_latent_ssm():
    node = {"name": "ssm.structured", "num_bases": 2, "hidden_size": 8}
    model = build("model", node, "model", {})
    assert isinstance(model, LatentSSM) and model.dim_z == 3 and model.action_dim == 1


def test_training_with_the_action_metric_term_lowers_it():
    """The term enters the objective: 30 steps of it halve its error (its parameters exist only
    when it is on, so checkpoints trained without it still load)."""
    torch.manual_seed(0)
    data = Blobs(16, 8)
    kwargs = dict(dim_a=2, dim_z=3, num_bases=4, hidden_size=16, lr=2e-3, window=8)
    model = StructuredSSM(**kwargs, action_metric_weight=10.0)
    assert "action_metric.log_scale" in model.state_dict()
    assert "action_metric.log_scale" not in StructuredSSM(**kwargs).state_dict()

    def term() -> float:
        torch.manual_seed(3)
        with torch.no_grad():
            return float(model.elbo(data.image, data.action)["action_metric"].mean())

    before = term()
    optimiser = torch.optim.Adam(model.parameters(), lr=5e-3)
    for _ in range(30):
        optimiser.zero_grad()
        model._step({"image": data.image, "action": data.action}, "val", False).backward()
        optimiser.step()
    assert term() < 0.5 * before
