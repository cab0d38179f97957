"""The GGIK CVAE: distribution shapes, the mixture prior, backbones, and a real tiny fit."""

import math

import lightning as L
import pytest
import torch

from robossl.build import build
from robossl.checkpoints import read_checkpoint, write_checkpoint
from robossl.errors import ConfigError
from robossl_ggik import graph as gr
from robossl_ggik.backbones import BACKBONES, build_backbone, count_parameters, matched_hidden
from robossl_ggik.checkpoints import load_model, read_shipped, save_shipped
from robossl_ggik.chunking import l2_cache_bytes
from robossl_ggik.dataset import IKProblems
from robossl_ggik.model import GGIK, MixturePrior, saved_architecture, warmup_beta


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


def _direct_mixture_log_prob(prior: MixturePrior, z: torch.Tensor) -> torch.Tensor:
    """The textbook form: every draw minus every component mean, squared and summed."""
    diff = (z[..., None, :] - prior.mu) * torch.exp(-prior.log_std)
    comp = (-0.5 * diff**2 - prior.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    return torch.logsumexp(torch.log_softmax(prior.logits, -1) + comp, dim=-1)


def test_mixture_log_prob_matmul_form_equals_direct_form_with_gradients():
    # Draw dims in front of the prior's (B, N) batch, as the K-draw KL calls it; far-off,
    # sharp components so a cancellation in the expanded quadratic form would show.
    gen = torch.Generator().manual_seed(3)
    kw = {"generator": gen, "dtype": torch.float64}
    logits = torch.randn(2, 5, 16, **kw).requires_grad_()
    mu = (3.0 + torch.randn(2, 5, 16, 8, **kw)).requires_grad_()
    log_std = (0.8 * torch.randn(2, 5, 16, 8, **kw) - 1.0).requires_grad_()
    z = (3.0 + torch.randn(7, 2, 5, 8, **kw)).requires_grad_()
    prior = MixturePrior(logits, mu, log_std)
    fast, direct = prior.log_prob(z), _direct_mixture_log_prob(prior, z)
    assert fast.shape == (7, 2, 5)
    torch.testing.assert_close(fast, direct, rtol=0, atol=1e-10)
    leaves = (logits, mu, log_std, z)
    for a, b in zip(
        torch.autograd.grad(fast.sum(), leaves),
        torch.autograd.grad(direct.sum(), leaves),
        strict=True,
    ):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-9)
    # float32, as training runs: close to the float64 value at the scale of the density.
    fast32 = MixturePrior(logits.float(), mu.float(), log_std.float()).log_prob(z.float())
    torch.testing.assert_close(fast32.double(), direct, rtol=1e-5, atol=1e-3)


def test_mixture_log_prob_stays_float32_under_bfloat16_autocast():
    # trainer.precision=bf16-mixed runs matmuls in bfloat16; the expanded quadratic form's
    # terms cancel by more than bfloat16 keeps, so the density opts out of autocast.
    gen = torch.Generator().manual_seed(5)
    logits, mu = torch.randn(4, 6, 16, generator=gen), 2.0 + torch.randn(4, 6, 16, 8, generator=gen)
    log_std = 0.5 * torch.randn(4, 6, 16, 8, generator=gen) - 1.0
    z = 2.0 + torch.randn(16, 4, 6, 8, generator=gen)
    exact = _direct_mixture_log_prob(MixturePrior(logits, mu, log_std), z)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        # as the heads hand them over under autocast: bfloat16 tensors
        prior = MixturePrior(logits.bfloat16(), mu.bfloat16(), log_std.bfloat16())
        fast = prior.log_prob(z.bfloat16())
        plain_bmm = torch.bmm(z[:1, 0].bfloat16(), z[:1, 0].bfloat16().transpose(1, 2))
    assert plain_bmm.dtype == torch.bfloat16  # autocast is on around the call
    assert fast.dtype == torch.float32
    rounded = _direct_mixture_log_prob(
        MixturePrior(*(t.bfloat16().float() for t in (logits, mu, log_std))), z.bfloat16().float()
    )
    torch.testing.assert_close(fast, rounded, rtol=1e-5, atol=1e-3)  # only the inputs' rounding
    assert (fast - exact).abs().max() < 0.05 * exact.abs().max()
    assert torch.get_float32_matmul_precision() == "highest"  # restored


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
    target = count_parameters(build_backbone("egnn", 9, 1, 64, 2, mlp_hidden=96))
    width = matched_hidden(kind, 9, 1, 64, 2, mlp_hidden=96)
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
    with pytest.raises(ConfigError, match=r"output='mlp'.*'egnn' \| 'anchors'"):
        GGIK(output="mlp")
    with pytest.raises(ConfigError, match=r"node_types='robot'"):
        GGIK(node_types="robot")
    with pytest.raises(ConfigError, match="mlp_hidden=0"):
        GGIK(mlp_hidden=0)


def test_bad_config_is_a_config_error_from_the_core_builder():
    with pytest.raises(ConfigError, match=r"model\.lr=nan"):
        build("model", {"name": "ggik.cvae", "lr": float("nan")}, "model", {})
    with pytest.raises(ConfigError, match=r"dataset\.batch_size=0"):
        build("dataset", {"name": "ggik.ik_problems", "batch_size": 0}, "dataset", {"seed": 0})


@pytest.mark.slow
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
    for key in ("train/loss", "val/loss", "val/prior_point_err", "val/elbo_nats"):
        assert torch.isfinite(trainer.callback_metrics[key])


def test_elbo_is_the_gaussian_log_likelihood_at_beta_one_minus_the_kl(batch):
    torch.manual_seed(0)
    model = GGIK(hidden=16, num_layers=2, latent_dim=4, beta=1e-3, rec_gain=10.0).eval()
    with torch.no_grad():
        out = model(batch)
        elbo = model.elbo(out["recon"], out["kl"], batch)
    anchor = batch["anchor"].to(torch.float32)
    std = (1.0 / (2.0 * (anchor + 10.0 * (1.0 - anchor)))).sqrt()[..., None].expand_as(out["recon"])
    log_lik = torch.distributions.Normal(out["recon"], std).log_prob(batch["pos"]).sum(-1)
    expected = (log_lik * batch["node_mask"]).sum(-1) - out["kl"]
    torch.testing.assert_close(elbo, expected, rtol=1e-5, atol=1e-3)
    assert elbo.shape == (batch["pos"].shape[0],)


def test_chunked_sampling_equals_one_pass(batch):
    torch.manual_seed(0)
    model = GGIK(hidden=16, num_layers=2).eval()
    g = {k: v[:3] for k, v in batch.items()}
    one = model.sample_points(g, 5, torch.Generator().manual_seed(4), chunk_edges=1 << 30)
    many = model.sample_points(g, 5, torch.Generator().manual_seed(4), chunk_edges=1)
    torch.testing.assert_close(one, many, atol=1e-5, rtol=0)
    calibrated = model.sample_points(g, 5, torch.Generator().manual_seed(4))
    torch.testing.assert_close(one, calibrated, atol=1e-5, rtol=0)


def _write_sysfs_caches(root, *caches: tuple[str, str]):
    """A ``/sys/devices/system/cpu/cpuN/cache`` tree: one ``indexN`` folder per (level, size)."""
    root.mkdir()
    for i, (level, size) in enumerate(caches):
        (root / f"index{i}").mkdir()
        (root / f"index{i}" / "level").write_text(level + "\n")
        (root / f"index{i}" / "size").write_text(size + "\n")
    return root


def test_l2_size_is_read_from_sysfs_and_defaults_to_1_mib(tmp_path):
    # Written trees, not this host's: its L2 may be 512 KiB, 2 MiB or unreadable.
    l1_l2 = _write_sysfs_caches(tmp_path / "a", ("1", "48K"), ("1", "64K"), ("2", "2048K"))
    assert l2_cache_bytes(l1_l2) == 2 << 20
    small = _write_sysfs_caches(tmp_path / "b", ("1", "32K"), ("2", "512K"), ("3", "32768K"))
    assert l2_cache_bytes(small) == 512 << 10
    in_mib = _write_sysfs_caches(tmp_path / "c", ("1", "32K"), ("2", "1M"))
    assert l2_cache_bytes(in_mib) == 1 << 20
    garbled_then_good = _write_sysfs_caches(tmp_path / "d", ("2", "lots"), ("2", "256K"))
    assert l2_cache_bytes(garbled_then_good) == 256 << 10
    no_l2 = _write_sysfs_caches(tmp_path / "e", ("1", "32K"), ("3", "8192K"))
    assert l2_cache_bytes(no_l2) == 1 << 20
    assert l2_cache_bytes(tmp_path / "absent") == 1 << 20


def test_mixture_log_prob_rejects_z_that_only_broadcasts():
    prior = MixturePrior(torch.zeros(2, 5, 3), torch.zeros(2, 5, 3, 4), torch.zeros(2, 5, 3, 4))
    with pytest.raises(ValueError, match="batch shape"):
        prior.log_prob(torch.zeros(5, 4))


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


def _old_layout(node_mask: torch.Tensor) -> torch.Tensor:
    """The one-hot every model before section 4.3.3's types read: x, y base, the rest robot."""
    old = torch.zeros(*node_mask.shape, 3, dtype=torch.float64)
    old[..., 1] = 1
    old[:, 1:3] = torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)
    return old * node_mask[..., None]


def test_models_without_the_new_keys_read_what_they_were_trained_on(batch, tmp_path):
    # A checkpoint saved before mlp_hidden / node_types / output / coord_gain existed.
    torch.manual_seed(0)
    model = GGIK(hidden=16, num_layers=2).eval()
    path = save_shipped(model, tmp_path / "old.ckpt")
    ckpt = read_checkpoint(path)
    for key in ("mlp_hidden", "node_types", "output", "coord_gain"):
        del ckpt["hyper_parameters"][key]
    write_checkpoint(ckpt, path)
    old = load_model(path)
    assert saved_architecture(ckpt["hyper_parameters"]) == saved_architecture(model.hparams)
    assert old.hparams.node_types == "authors" and old.hparams.output == "egnn"
    assert old.output_head is None
    feats = old._node_features(batch)
    torch.testing.assert_close(feats[..., :3].double(), _old_layout(batch["node_mask"]))
    a = model.sample_points(batch, 3, torch.Generator().manual_seed(2))
    b = old.sample_points(batch, 3, torch.Generator().manual_seed(2))
    assert torch.equal(a, b)


def test_dissertation_node_types_reach_the_networks(batch):
    model = GGIK(hidden=16, num_layers=1, node_types="dissertation")
    feats = model._node_features(batch)
    torch.testing.assert_close(feats[..., :3], batch["node_type"].to(feats.dtype))
    ee = 2 * batch["dof"] + 2
    rows = torch.arange(len(ee))
    assert (feats[rows, ee, gr.END_EFFECTOR] == 1).all()
    assert (feats[:, [0, 3], gr.BASE] == 1).all()


def test_a_pretrained_model_must_match_the_shipped_node_types_and_widths():
    hparams, _ = read_shipped("multi_robot")
    size = dict(hidden=hparams["hidden"], num_layers=hparams["num_layers"])
    shipped = dict(size, mlp_hidden=hparams["mlp_hidden"], node_types=hparams["node_types"])
    GGIK(**shipped, pretrained="multi_robot")  # the matching network loads
    with pytest.raises(ConfigError, match="model.node_types='dissertation'"):
        GGIK(**{**shipped, "node_types": "authors"}, pretrained="multi_robot")
    with pytest.raises(ConfigError, match="model.mlp_hidden=128"):
        GGIK(**{**shipped, "mlp_hidden": None}, pretrained="multi_robot")
    with pytest.raises(ConfigError, match="model.output='egnn'"):
        GGIK(**shipped, output="anchors", pretrained="multi_robot")


def test_the_authors_widths_nodes_and_messages_64_mlps_128():
    model = GGIK(hidden=64, mlp_hidden=128, num_layers=5)
    layer = model.decoder.layers[0]
    assert layer.edge_in_i.out_features == 128 and layer.edge_rest[2].out_features == 64
    assert layer.phi_x[0].out_features == 128 and layer.phi_h[-1].out_features == 64
    assert model.prior_head[0].out_features == 128
    assert len(model.decoder.layers) == 5 and model.enc_full.embed.out_features == 64
    # a wider MLP costs parameters; mlp_hidden=None is width 64 throughout
    assert count_parameters(model) > count_parameters(GGIK(hidden=64, num_layers=5))


def _orthogonal(generator: torch.Generator, reflect: bool) -> torch.Tensor:
    q, _ = torch.linalg.qr(torch.randn(3, 3, generator=generator, dtype=torch.float64))
    if (torch.linalg.det(q) < 0) != reflect:
        q = q @ torch.diag(torch.tensor([1.0, 1.0, -1.0], dtype=torch.float64))
    return q


@pytest.mark.parametrize("output", ["egnn", "anchors"])
@pytest.mark.parametrize("reflect", [False, True])
def test_prior_and_decoder_are_e3_equivariant(batch, output, reflect):
    torch.manual_seed(0)
    model = GGIK(
        hidden=16, num_layers=2, node_types="dissertation", output=output, coord_gain=1.0
    ).double()
    batch = {k: v.double() if v.is_floating_point() else v for k, v in batch.items()}
    gen = torch.Generator().manual_seed(1)
    rot, shift = _orthogonal(gen, reflect), torch.randn(3, generator=gen, dtype=torch.float64)
    moved = dict(batch, pos=batch["pos"] @ rot.T + shift)  # the whole problem, rigidly
    h, prior = model.encode_prior(batch)
    h_moved, prior_moved = model.encode_prior(moved)
    torch.testing.assert_close(h_moved, h, atol=1e-10, rtol=0)  # invariant features
    torch.testing.assert_close(prior_moved.mu, prior.mu, atol=1e-10, rtol=0)
    z = prior.sample(3, torch.Generator().manual_seed(2))
    out, out_moved = model.decode(batch, h, z), model.decode(moved, h_moved, z)
    mask = batch["node_mask"]
    start = model._partial(batch)[0]
    assert (out - start)[:, mask].norm(dim=-1).mean() > 0.05, "points barely moved: vacuous"
    expected = (out @ rot.T + shift)[:, mask]
    torch.testing.assert_close(out_moved[:, mask], expected, atol=1e-10, rtol=0)


def test_the_anchor_output_places_nodes_far_from_the_first_step(batch):
    # What the option is for: at init the tiny coordinate gain leaves unknown nodes near p0,
    # the anchor head moves them by a sizeable fraction of the robot's reach.
    def mean_step(output: str) -> float:
        torch.manual_seed(0)
        model = GGIK(hidden=32, num_layers=2, output=output).eval()
        h, prior = model.encode_prior(batch)
        pts = model.decode(batch, h, prior.sample(1)[0])
        free = batch["node_mask"] & ~batch["anchor"]
        return (pts - model._partial(batch)[0])[free].norm(dim=-1).mean().item()

    assert mean_step("egnn") < 0.01
    assert mean_step("anchors") > 0.1


def test_the_authors_layout_has_their_parameter_count_and_trains(batch):
    # 1,366,242: the authors' train.sh model counted in their own code (authors_side.py count)
    authors = GGIK(hidden=64, mlp_hidden=128, num_layers=5, layout="authors")
    assert count_parameters(authors) == 1_366_242
    assert count_parameters(GGIK(hidden=64, mlp_hidden=128, num_layers=5)) == 991_679
    torch.manual_seed(0)
    model = GGIK(hidden=16, mlp_hidden=24, num_layers=2, layout="authors", kl_samples=4)
    out = model(batch)
    b, n = batch["node_mask"].shape
    assert out["recon"].shape == (b, n, 3) and out["kl"].shape == (b,)
    assert model.sample_points(batch, 3, chunk_edges=1 << 30).shape == (b, 3, n, 3)
    opt = torch.optim.AdamW(model.parameters(), 3e-3)
    losses = []
    for _ in range(30):
        out = model(batch)
        loss = model.reconstruction(out["recon"], batch).mean() + 1e-3 * out["kl"].mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0]


def test_the_authors_layout_is_not_equivariant_and_says_what_it_needs(batch):
    # Their coordinate lift is what breaks E(3) equivariance; ours keeps it (test above).
    torch.manual_seed(0)
    model = GGIK(hidden=16, num_layers=2, layout="authors", coord_gain=1.0).double()
    batch = {k: v.double() if v.is_floating_point() else v for k, v in batch.items()}
    rot = _orthogonal(torch.Generator().manual_seed(1), reflect=False)
    moved = dict(batch, pos=batch["pos"] @ rot.T)
    h, _ = model.encode_prior(batch)
    h_moved, _ = model.encode_prior(moved)
    assert (h_moved - h).abs().max() > 1e-3
    with pytest.raises(ConfigError, match="layout=authors"):
        GGIK(layout="authors", output="anchors")
    assert saved_architecture({})["layout"] == "ours"  # older checkpoints load as they were
