"""The GGIK CVAE: distribution shapes, the mixture prior, backbones, and a real tiny fit."""

import lightning as L
import pytest
import torch

from robossl.build import build
from robossl.errors import ConfigError
from robossl_ggik.backbones import BACKBONES, build_backbone, count_parameters, matched_hidden
from robossl_ggik.dataset import IKProblems
from robossl_ggik.model import GGIK, MixturePrior, warmup_beta


@pytest.fixture(scope="module")
def batch():
    dm = IKProblems(robots=["ur10", "panda"], num_train=16, num_val=0, batch_size=16, seed=3)
    dm.setup()
    return dm.graphs(torch.arange(16))


def test_prior_and_posterior_shapes(batch):
    model = GGIK(hidden=16, num_layers=2, latent_dim=4, num_components=3)
    h, prior = model.encode_prior(batch)
    b, n = batch["node_mask"].shape
    assert h.shape == (b, n, 16)
    assert prior.logits.shape == (b, n, 3)
    assert prior.mu.shape == prior.log_std.shape == (b, n, 3, 4)
    mu, log_std = model.encode_posterior(batch, h)
    assert mu.shape == log_std.shape == (b, n, 4)
    out = model(batch)
    assert out["recon"].shape == (b, n, 3) and out["kl"].shape == (b,)
    assert model.sample_points(batch, 5).shape == (b, 5, n, 3)


def test_mixture_log_prob_matches_direct_sum():
    gen = torch.Generator().manual_seed(0)
    logits, mu = torch.randn(2, 3, generator=gen), torch.randn(2, 3, 4, generator=gen)
    log_std = 0.3 * torch.randn(2, 3, 4, generator=gen)
    prior = MixturePrior(logits, mu, log_std)
    z = torch.randn(2, 4, generator=gen)
    direct = torch.zeros(2)
    for k in range(3):
        comp = torch.distributions.Normal(mu[:, k], log_std[:, k].exp()).log_prob(z).sum(-1)
        direct += torch.softmax(logits, -1)[:, k] * comp.exp()
    torch.testing.assert_close(prior.log_prob(z), direct.log())
    assert prior.sample(7, gen).shape == (7, 2, 4)


def test_mixture_samples_follow_the_weights():
    # Two far-apart components with weights 0.8 / 0.2: the sample shares must match.
    logits = torch.log(torch.tensor([[0.8, 0.2]]))
    mu = torch.tensor([[[-10.0], [10.0]]])
    prior = MixturePrior(logits, mu, torch.full((1, 2, 1), -3.0))
    s = prior.sample(4000, torch.Generator().manual_seed(1))
    share = (s > 0).float().mean().item()
    assert abs(share - 0.2) < 0.03


@pytest.mark.parametrize("kind", [k for k in BACKBONES if k != "egnn"])
def test_baseline_widths_match_the_egnn_parameter_count(kind):
    target = count_parameters(build_backbone("egnn", 9, 1, 64, 2))
    width = matched_hidden(kind, 9, 1, 64, 2)
    net = build_backbone(kind, 9, 1, width, 2)
    assert abs(count_parameters(net) - target) / target < 0.1
    h, x = torch.randn(2, 6, 9), torch.randn(2, 6, 3)
    e = torch.rand(2, 6, 6, 1)
    mask = torch.ones(2, 6, dtype=torch.bool)
    mask[1, -2:] = False
    h_out, x_out = net(h, x, e, mask)
    assert h_out.shape == (2, 6, width) and x_out.shape == (2, 6, 3)


def test_bad_hyperparameters_are_named():
    with pytest.raises(ConfigError, match=r"backbone='transformer'.*'egnn' \| 'mpnn'"):
        GGIK(backbone="transformer")
    with pytest.raises(ConfigError, match="hidden=0"):
        GGIK(hidden=0)
    with pytest.raises(ConfigError, match="pretrained='r2d2'"):
        GGIK(pretrained="r2d2")


def test_bad_config_is_a_config_error_from_the_core_builder():
    with pytest.raises(ConfigError, match=r"model\.lr=nan"):
        build("model", {"name": "ggik", "lr": float("nan")}, "model", {})
    with pytest.raises(ConfigError, match=r"dataset\.batch_size=0"):
        build("dataset", {"name": "ggik.ik_problems", "batch_size": 0}, "dataset", {"seed": 0})


def test_loss_decreases_on_a_tiny_real_fit():
    torch.manual_seed(0)
    dm = IKProblems(robots="panda", num_train=64, num_val=0, batch_size=64, seed=0)
    dm.setup()
    batch = dm.graphs(torch.arange(64))
    model = GGIK(hidden=32, num_layers=2, lr=3e-3)
    opt = model.configure_optimizers()["optimizer"]

    def loss() -> torch.Tensor:
        out = model(batch)
        return model.reconstruction(out["recon"], batch).mean() + out["kl"].mean()

    torch.manual_seed(1)
    with torch.no_grad():
        before = loss().item()
    for _ in range(60):
        opt.zero_grad()
        loss().backward()
        opt.step()
    torch.manual_seed(1)
    with torch.no_grad():
        after = loss().item()
    assert after < 0.6 * before, (before, after)


def test_lightning_fit_logs_train_and_val_loss(tmp_path):
    dm = IKProblems(robots="panda", num_train=32, num_val=16, batch_size=16, seed=0)
    model = GGIK(hidden=16, num_layers=1)
    trainer = L.Trainer(
        max_epochs=1,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        default_root_dir=tmp_path,
        enable_model_summary=False,
    )
    trainer.fit(model, datamodule=dm)
    for key in ("train/loss", "val/loss", "val/prior_point_err"):
        assert torch.isfinite(trainer.callback_metrics[key])


def test_chunked_sampling_equals_one_pass(batch):
    torch.manual_seed(0)
    model = GGIK(hidden=16, num_layers=2).eval()
    g = {k: v[:3] for k, v in batch.items()}
    one = model.sample_points(g, 5, torch.Generator().manual_seed(4), chunk_edges=1 << 30)
    many = model.sample_points(g, 5, torch.Generator().manual_seed(4), chunk_edges=1)
    torch.testing.assert_close(one, many, atol=1e-5, rtol=0)


def test_many_draw_kl_agrees_with_one_draw_on_average_and_varies_less(batch):
    def kl_estimates(kl_samples: int) -> torch.Tensor:
        torch.manual_seed(0)
        model = GGIK(hidden=16, num_layers=2, latent_dim=4, num_components=3, kl_samples=kl_samples)
        model.eval()
        with torch.no_grad():
            return torch.stack([model(batch)["kl"].mean() for _ in range(40)])

    one, many = kl_estimates(1), kl_estimates(64)
    assert many.std() < 0.3 * one.std()
    assert abs(many.mean() - one.mean()) < 3 * one.std() / 40**0.5 + 1e-6


def test_beta_warms_up_log_linearly_to_its_final_value():
    values = [warmup_beta(step, 1.0, 1e-4, 100) for step in (0, 50, 100, 500)]
    assert values == pytest.approx([1e-4, 1e-2, 1.0, 1.0])
    assert warmup_beta(50, 1e-3, None, 0) == 1e-3
    with pytest.raises(ConfigError, match="go together"):
        GGIK(hidden=8, num_layers=1, beta_start=1e-4)
