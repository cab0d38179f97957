"""Chapter 3 evaluators on tiny trained models: outputs exist, values are finite, figures are
logged and the returned metrics are not (the core logs those, once)."""

import csv
import math

import lightning as L
import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from torch.utils.data import DataLoader, Dataset
from torch.utils.tensorboard import SummaryWriter

from robossl.context import EvalContext
from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec
from robossl.validation import check_kwargs
from robossl_ssm.dataset import RolloutDataModule, batches
from robossl_ssm.evaluators.latent_map import LatentMap, angle_indices, linear_r2, probe_targets
from robossl_ssm.evaluators.mpc_protocols import alternating_steps
from robossl_ssm.evaluators.mpc_tracking import MPCTracking
from robossl_ssm.evaluators.prediction import Prediction
from robossl_ssm.evaluators.regression import Regression, fit_predict
from robossl_ssm.multimodal import MultimodalSSM
from robossl_ssm.simulators.pendulum import make_pendulum
from robossl_ssm.simulators.reacher import make_reacher
from robossl_ssm.structured import StructuredSSM


def _fit(model, datamodule, root, epochs=2):
    L.Trainer(
        max_epochs=epochs,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=root,
    ).fit(model, datamodule=datamodule)
    if isinstance(model, StructuredSSM):
        model.after_fit(datamodule)  # as the runner does after fit
    return model.eval()


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    """A real (tiny) pendulum rollout set and a structured model fitted on it."""
    root = tmp_path_factory.mktemp("pendulum")
    torch.manual_seed(0)
    dm = RolloutDataModule(
        simulator=SimulatorSpec.of(make_pendulum),
        cache_dir=str(root / "cache"),
        num_episodes=10,
        episode_length=10,
        val_fraction=0.3,
        batch_size=5,
        num_workers=0,
    )
    model = StructuredSSM(action_dim=1, num_bases=3, hidden_size=16, window=8, lr=1e-3)
    return _fit(model, dm, root), dm


class _Pushes(Dataset):
    def __init__(self, n, length, seed):
        g = torch.Generator().manual_seed(seed)
        self.action = torch.randn(n, length, 2, generator=g)
        pos = torch.cumsum(0.05 * self.action, 1).clamp(-1, 1)
        grid = torch.arange(64.0)
        gx = torch.exp(-((grid - (32 + 20 * pos[..., :1])) ** 2) / 32)
        gy = torch.exp(-((grid - (32 + 20 * pos[..., 1:])) ** 2) / 32)
        self.image = (gy[..., :, None] * gx[..., None, :])[:, :, None]
        self.proprio = pos[:, :, None, :].expand(-1, -1, 32, -1).repeat(1, 1, 1, 3)
        self.force_torque = torch.randn(n, length, 32, 6, generator=g)
        self.state = torch.cat([pos, torch.zeros(n, length, 1)], -1)

    def __len__(self):
        return len(self.action)

    def __getitem__(self, i):
        keys = ("image", "action", "proprio", "force_torque", "state")
        return {k: getattr(self, k)[i] for k in keys}


class _PushData(L.LightningDataModule):
    """Synthetic pushes with the public interface of ``RolloutDataModule`` the evaluators use."""

    state_names = ["x", "y", "yaw"]

    def train_dataloader(self):
        gen = torch.Generator().manual_seed(0)
        return DataLoader(_Pushes(8, 8, 0), batch_size=4, shuffle=True, generator=gen)

    def val_dataloader(self):
        return DataLoader(_Pushes(4, 8, 1), batch_size=4)

    def test_batches(self, max_batches=None, device=None):
        return batches(self.val_dataloader(), max_batches, device)

    def train_batches(self, max_batches=None, device=None):
        return batches(self.train_dataloader(), max_batches, device)


def _ctx(tmp_path, name, model, dm, simulator=None):
    """The context the runner gives evaluator ``ssm.<name>`` (its key, folder and writer)."""
    out = tmp_path / name
    out.mkdir()
    writer = SummaryWriter(str(tmp_path / "tb"))
    device = None if model is None else torch.device("cpu")
    return EvalContext(None, model, dm, simulator, None, out, writer, 0, f"ssm.{name}", device)


def _logged(ctx):
    """``(scalar tags, image tags)`` the evaluator wrote to TensorBoard."""
    ctx.log.close()
    acc = EventAccumulator(str(ctx.output_dir.parent / "tb"))
    acc.Reload()
    return set(acc.Tags()["scalars"]), set(acc.Tags()["images"])


def _finite(metrics):
    return metrics and all(math.isfinite(v) for v in metrics.values())


def test_prediction_writes_tables_strips_and_tensorboard(pendulum, tmp_path):
    model, dm = pendulum
    ctx = _ctx(tmp_path, "prediction", model, dm)
    ev = Prediction(horizon=5, weightings=["heteroscedastic", "homoscedastic"], num_strips=1)
    metrics = ev(ctx)
    assert _finite(metrics)
    for cond in ("clean", "noise", "occlusion", "dropped"):
        for w in ("heteroscedastic", "homoscedastic"):
            assert f"{cond}/{w}/ssim" in metrics and 0 < metrics[f"{cond}/{w}/ssim"] <= 1
        assert (ctx.output_dir / f"strip_{cond}_0.png").is_file()
    assert metrics["noise/alpha_min"] < metrics["clean/alpha_min"]
    for name in ("summary.csv", "summary.md", "per_step.csv", "per_step.png", "alpha.csv"):
        assert (ctx.output_dir / name).is_file()
    scalars, images = _logged(ctx)
    assert not scalars  # returned metrics are logged by the core, not again here
    assert {"eval/ssm.prediction/per_step", "eval/ssm.prediction/strip_noise_0"} <= images
    assert metrics["clean/homoscedastic/rmse"] > 0 and metrics["last_frame/rmse"] > 0


def test_latent_map_draws_and_probes(pendulum, tmp_path):
    model, dm = pendulum
    ctx = _ctx(tmp_path, "latent_map", model, dm)
    metrics = LatentMap(horizon=5, max_batches=1)(ctx)
    assert _finite(metrics)
    assert "inferred/r2/angle" in metrics
    assert "predicted/occluded_heteroscedastic/r2/angle" in metrics
    assert (ctx.output_dir / "inferred.png").is_file()
    assert (ctx.output_dir / "predicted.png").is_file()
    assert (ctx.output_dir / "r2.csv").is_file()


def test_mpc_tracks_on_the_real_pendulum(pendulum, tmp_path):
    model, dm = pendulum
    ctx = _ctx(tmp_path, "mpc", model, dm, simulator=SimulatorSpec.of(make_pendulum))
    ev = MPCTracking(
        steps=4, horizon=3, settings=[[1, 2]], trials=1, repeats=1, max_iters=3, goal_qpos=[3.1]
    )
    model.train()  # whatever state it gets, the evaluator hands the shared model back so
    try:
        metrics = ev(ctx)
        assert model.training
    finally:
        model.eval()
    assert _finite(metrics)
    assert set(metrics) >= {"heteroscedastic/cost", "homoscedastic/No1_D2/cost"}
    assert metrics["heteroscedastic/No1_D2/episodes"] == 1  # trials x repeats: a rate's trials
    for name in ("episodes.csv", "summary.md", "costs.png", "trajectory.png"):
        assert (ctx.output_dir / name).is_file()
    assert _logged(ctx) == (set(), {"eval/ssm.mpc/costs", "eval/ssm.mpc/trajectory"})


def test_regression_and_prediction_on_the_multimodal_model(tmp_path):
    torch.manual_seed(0)
    model = MultimodalSSM(modalities="VHP", dim_z=4, num_bases=3, hidden_size=16, lr=2e-3)
    dm = _PushData()
    _fit(model, dm, tmp_path, epochs=1)
    ctx = _ctx(tmp_path, "regression", model, dm)
    metrics = Regression(
        num_condition=3, horizon=4, probes=["linear", "mlp"], pusher_columns=[0, 1]
    )(ctx)
    assert _finite(metrics) and metrics["filtered/rmse"] > 0 and metrics["constant/rmse"] > 0
    assert {"mlp/predicted/rmse", "pusher/filtered/rmse", "pusher/mlp/filtered/rmse"} <= set(
        metrics
    )
    assert "pusher/constant/rmse" in metrics
    assert (ctx.output_dir / "regression.csv").is_file()
    ctx2 = _ctx(tmp_path, "prediction", model, dm)
    pred = Prediction(num_condition=3, horizon=4, conditions={"clean": []}, num_strips=1)(ctx2)
    assert _finite(pred) and "clean/psnr" in pred


@pytest.mark.parametrize(
    "target, kwargs, key",
    [
        (Regression, {"probes": ["ridge"]}, "probes"),
        (Regression, {"probes": []}, "probes"),
        (Prediction, {"horizon": 0}, "horizon"),
        (Prediction, {"conditions": {"fog": [{"kind": "blur", "level": 0.3}]}}, "conditions"),
        (Prediction, {"weightings": ["robust"]}, "weightings"),
        (MPCTracking, {"occlusion_level": 1.5}, "occlusion_level"),
        (MPCTracking, {"settings": [[1, -1]]}, "settings"),
        (LatentMap, {"max_batches": 0}, "max_batches"),
    ],
)
def test_bad_evaluator_arguments_are_config_errors_naming_the_key(target, kwargs, key):
    with pytest.raises(ConfigError, match=f"evaluators.x.{key}"):
        check_kwargs(target, kwargs, "evaluators.x")


def test_evaluator_relations_are_checked_by_the_constructor():
    with pytest.raises(ConfigError, match="duration"):
        MPCTracking(steps=4, settings=[[1, 5]])
    with pytest.raises(ConfigError, match="occluded_frames"):
        LatentMap(num_condition=2, occluded_frames=3)


def test_weightings_the_model_does_not_offer_are_config_errors(tmp_path):
    model = MultimodalSSM(modalities="V", dim_z=4, num_bases=3, hidden_size=16).eval()
    ctx = _ctx(tmp_path, "prediction", model, _PushData())
    with pytest.raises(ConfigError, match="offers: none"):
        Prediction(num_condition=3, horizon=4, weightings=["heteroscedastic"])(ctx)


@pytest.mark.slow
def test_linear_probe_recovers_a_linear_map_and_mlp_a_nonlinear_one():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(600, 3))
    linear, curved = x @ [[1.0, 0.0], [2.0, 1.0], [0.0, -1.0]], np.c_[x[:, 0] ** 2, np.abs(x[:, 1])]
    assert np.abs(fit_predict("linear", x[:500], linear[:500], x[500:]) - linear[500:]).max() < 1e-9
    mlp = fit_predict("mlp", x[:500], curved[:500], x[500:])
    ols = fit_predict("linear", x[:500], curved[:500], x[500:])
    assert np.abs(mlp - curved[500:]).mean() < 0.5 * np.abs(ols - curved[500:]).mean()
    # the MIT data's probe: one hidden layer of 50 units; a single unit cannot bend both ways
    mit = fit_predict("mlp", x[:500], curved[:500], x[500:], mlp_hidden=(50,))
    tiny = fit_predict("mlp", x[:500], curved[:500], x[500:], mlp_hidden=(1,))
    assert np.abs(mit - curved[500:]).mean() < 0.5 * np.abs(tiny - curved[500:]).mean()


def test_latent_map_probes_named_joint_angles_through_cos_sin():
    # The reacher's joint angles are named "shoulder" and "wrist", not "angle": listed in
    # angle_columns they must be probed through cos/sin, or the wrapped shoulder (which jumps
    # from pi to -pi) cannot be fitted linearly even from latents that hold it exactly.
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, size=(400, 2))
    state = np.concatenate([q, rng.normal(size=(400, 2))], 1)
    z = np.concatenate([np.cos(q), np.sin(q), state[:, 2:]], 1)
    names = ["shoulder", "wrist", "shoulder_velocity", "wrist_velocity"]
    targets = probe_targets(state, names, angle_columns=[0, 1])
    assert targets["shoulder"].shape == (400, 2) and targets["shoulder_velocity"].shape == (400,)
    assert linear_r2(z, targets["shoulder"]) > 0.999
    assert linear_r2(z, targets["wrist"]) > 0.999
    assert linear_r2(z, probe_targets(state, names)["shoulder"]) < 0.9  # raw angle: no ring
    assert angle_indices(["angle", "angular_velocity"]) == {0}  # the pendulum default
    with pytest.raises(ConfigError, match="angle_columns"):
        angle_indices(names, [4])


def _reacher_mpc(tmp_path, simulator=None, **options):
    """A tiny untrained reacher model (calibrated as if trained) and an MPC evaluator."""
    torch.manual_seed(0)
    model = StructuredSSM(action_dim=2, dim_a=4, dim_z=4, num_bases=3, hidden_size=16).eval()
    model.reference_error.fill_(50.0)  # as if calibrated on training frames
    simulator = simulator or SimulatorSpec.of(make_reacher)
    ctx = _ctx(tmp_path, "mpc", model, None, simulator=simulator)
    options = {
        "trials": 1,
        "max_iters": 2,
        "goal_qpos": [0.5, -0.8],
        "joint_columns": [0, 1],
    } | options
    return ctx, MPCTracking(**options)


@pytest.mark.slow
@pytest.mark.parametrize("options", [{"line_search": True}, {"planner": "cem", "cem_samples": 16}])
def test_mpc_planner_options_run_on_the_reacher(tmp_path, options):
    """The line-searched QP iteration and the cross-entropy planner drive the same episodes and
    record whether each step's plan settled."""
    ctx, ev = _reacher_mpc(tmp_path, steps=3, horizon=3, settings=[[0, 0]], repeats=1, **options)
    metrics = ev(ctx)
    for w in ("heteroscedastic", "homoscedastic"):
        assert 0.0 <= metrics[f"{w}/No0_D0/converged"] <= 1.0
        assert 0.0 <= metrics[f"{w}/No0_D0/stalled"] <= 1.0
        assert metrics[f"{w}/No0_D0/qp_goal_dist"] > 0.0
        assert metrics[f"{w}/No0_D0/cost"] > 0.0
    if "planner" in options:
        assert metrics["homoscedastic/No0_D0/stalled"] == 0.0  # no line search to stall


def _velocity_planner(folder, planner, weighting, **sizes):
    """The MPC evaluator on the velocity reacher (u = 0 holds still) with one planner."""
    folder.mkdir(exist_ok=True)
    velocity = SimulatorSpec.of(make_reacher, control_mode="velocity", action_repeat=25)
    options = dict(settings=[[0, 0]], repeats=1, weightings=[weighting], planner=planner)
    return _reacher_mpc(folder, velocity, **options, **sizes)


def test_the_joint_cost_oracle_reaches_the_goal_on_the_true_velocity_reacher(tmp_path):
    """True dynamics and the true joint cost: the bound the table compares the learned
    planners with must itself reach the goal, whatever the (here untrained) model."""
    sizes = dict(steps=8, horizon=3, cem_samples=32, max_iters=3)
    ctx, ev = _velocity_planner(tmp_path / "oracle", "oracle_joint", "heteroscedastic", **sizes)
    metrics = ev(ctx)
    assert metrics["heteroscedastic/No0_D0/final_error"] < 0.1
    assert metrics["heteroscedastic/cost"] < metrics["zero_control/cost"]
    # the model planners never reach it with these untrained weights: the oracle is not them
    ctx, ev = _velocity_planner(tmp_path / "cem", "cem", "heteroscedastic", **sizes)
    assert ev(ctx)["heteroscedastic/No0_D0/final_error"] > 0.3


def test_the_latent_cost_oracle_filters_the_frames_it_renders(tmp_path):
    sizes = dict(steps=2, horizon=2, cem_samples=4, max_iters=1)
    ctx, ev = _velocity_planner(tmp_path / "oracle", "oracle_dynamics", "homoscedastic", **sizes)
    metrics = ev(ctx)
    assert np.isfinite(metrics["homoscedastic/cost"])
    assert metrics["homoscedastic/No0_D0/planned_goal_dist"] > 0.0


@pytest.mark.slow
def test_mpc_on_the_reacher_goal_and_diagnostics(tmp_path):
    """Both joints reach the goal pose, the diagnostics are recorded, u = 0 is the bar."""
    ctx, ev = _reacher_mpc(tmp_path, steps=5, horizon=3, settings=[[0, 0], [1, 2]], repeats=1)
    _, q_goal = ev._goal(make_reacher(random_state=0))
    np.testing.assert_allclose(q_goal, [0.5, -0.8], atol=1e-9)
    metrics = ev(ctx)
    for w in ("heteroscedastic", "homoscedastic"):
        assert metrics[f"{w}/No0_D0/latent_dev"] == 0.0
        assert math.isnan(metrics[f"{w}/No0_D0/alpha_occluded"])
        assert metrics[f"{w}/No1_D2/latent_dev"] >= 0.0
        assert metrics[f"{w}/No1_D2/alpha_occluded"] > 0
        assert metrics[f"{w}/No1_D2/alpha_clean"] > 0
        assert metrics[f"{w}/No1_D2/final_error"] >= 0.0
        assert 0.0 <= metrics[f"{w}/No1_D2/saturation"] <= 1.0
        joints = metrics[f"{w}/No1_D2/cost_joint0"] + metrics[f"{w}/No1_D2/cost_joint1"]
        assert joints == pytest.approx(metrics[f"{w}/No1_D2/cost"])
        assert metrics[f"{w}/No0_D0/goal_dist_start"] > 0.0
        assert metrics[f"{w}/No0_D0/planned_goal_dist"] > 0.0
        assert metrics[f"{w}/No0_D0/qp_goal_dist"] > 0.0
        assert metrics[f"{w}/No0_D0/drift_goal_dist"] > 0.0
        assert 0.0 <= metrics[f"{w}/No0_D0/converged"] <= 1.0
        # the arm moves under the controls, so holding the current frame has an error
        assert metrics[f"{w}/No0_D0/static_se"] > 0.0 and metrics[f"{w}/No0_D0/model_se"] > 0.0
    assert metrics["zero_control/cost"] > 0
    with open(ctx.output_dir / "episodes.csv") as f:
        episodes = list(csv.DictReader(f))
    zero = {r["trial"]: float(r["cost"]) for r in episodes if r["weighting"] == "zero_control"}
    assert zero == {"0": pytest.approx(metrics["zero_control/cost"])}
    for w in ("heteroscedastic", "homoscedastic"):
        mine = [float(r["cost"]) for r in episodes if r["weighting"] == w and r["count"] == "0"]
        assert metrics[f"{w}/No0_D0/beats_zero"] == float(mine[0] < zero["0"])
    summary = (ctx.output_dir / "summary.md").read_text()
    assert "zero_control" in summary and "latent_dev" in summary
    assert (ctx.output_dir / "trajectory.png").is_file()


@pytest.mark.slow
def test_mpc_episode_does_not_depend_on_the_episodes_before_it(tmp_path):
    # An unoccluded episode is a function of its trial alone, so its repeats must cost the same;
    # a solver warm start carried over from the previous episode made them differ (and broke
    # the pairing of the with/without-weighting ablation).
    ctx, ev = _reacher_mpc(
        tmp_path,
        steps=6,
        horizon=4,
        settings=[[0, 0], [2, 2]],
        repeats=3,
        max_iters=3,
        weightings=["homoscedastic"],
    )
    ev(ctx)
    with open(ctx.output_dir / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    clean = [float(r["cost"]) for r in rows if r["count"] == "0"]
    assert len(clean) == 3
    assert clean == [clean[0]] * 3


def test_alternating_protocol_occludes_every_other_pair_of_frames():
    assert alternating_steps(2, 2, 10) == {2, 3, 6, 7}
    assert alternating_steps(1, 3, 8) == {1, 2, 3, 5, 6, 7}


@pytest.mark.slow
def test_mpc_alternating_protocol_on_the_velocity_reacher(tmp_path):
    """Fig. 3.11's setting runs beside Fig. 3.10's, occludes exactly its pattern, is drawn."""
    velocity = SimulatorSpec.of(make_reacher, control_mode="velocity", action_repeat=25)
    ctx, ev = _reacher_mpc(
        tmp_path, velocity, steps=6, horizon=3, settings=[[0, 0]], alternate=[2, 2], repeats=1
    )
    metrics = ev(ctx)
    for w in ("heteroscedastic", "homoscedastic"):
        assert metrics[f"{w}/alt2_2/alpha_occluded"] < metrics[f"{w}/alt2_2/alpha_clean"]
        assert metrics[f"{w}/alt2_2/latent_dev"] > 0.0
        assert metrics[f"{w}/alt2_2/tail_error"] >= 0.0
    # with velocity control u = 0 holds the start pose: its final error is the initial one
    env = velocity(random_state=1_000)
    q0 = env.reset().observation["state"][:2]
    assert metrics["zero_control/final_error"] == pytest.approx(
        float(np.linalg.norm(ev._error(np.array([0.5, -0.8]), q0))), abs=0.01
    )
    with open(ctx.output_dir / "episodes.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["setting"] == "alt2_2"]
    assert len(rows) == 2 and rows[0]["count"] == "1" and rows[0]["duration"] == "2"
    assert (ctx.output_dir / "alternating.png").is_file()
    with pytest.raises(ConfigError, match="settings"):
        MPCTracking(settings=[], alternate=None)
