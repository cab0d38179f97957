"""GGIK evaluators (section 4.8) on a tiny model and tiny data: files, ranges, TensorBoard,
statistics against hand computations, DBSCAN on a constructed two-solution set, bad config
through the core's builder, and the same metrics in any evaluator order."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from torch.utils.tensorboard import SummaryWriter

from robossl.build import build
from robossl.context import EvalContext
from robossl.errors import ConfigError
from robossl_ggik.dataset import IKProblems
from robossl_ggik.evaluators.accuracy import Accuracy
from robossl_ggik.evaluators.generalization import Generalization
from robossl_ggik.evaluators.joint_limits import (
    JointLimits,
    nearest_in_limits,
    uniform_within_rate,
)
from robossl_ggik.evaluators.multimodality import Multimodality, count_clusters
from robossl_ggik.evaluators.refinement import Refinement
from robossl_ggik.evaluators.table_statistics import (
    accuracy_stats,
    authors_error_stats,
    authors_keep_mask,
    error_stats,
    table_row,
)
from robossl_ggik.evaluators.timing import Timing
from robossl_ggik.model import GGIK
from robossl_robots import robots

STAT_COLS = ("mean", "min", "max", "Q1", "Q3")


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return GGIK(hidden=8, num_layers=1, latent_dim=4, num_components=2).eval()


@pytest.fixture(scope="module")
def data():
    dm = IKProblems(robots=["ur10", "panda"], num_train=8, num_val=6, batch_size=4, seed=0)
    dm.setup()
    return dm


@pytest.fixture
def make_ctx(model, data, tmp_path):
    writer = SummaryWriter(tmp_path / "tb")

    def make(folder_name, datamodule=data, the_model=model, key=None):
        folder = tmp_path / folder_name
        folder.mkdir()
        return EvalContext(
            cfg=None,
            model=the_model,
            datamodule=datamodule,
            simulator=None,
            trainer=None,
            output_dir=folder,
            log=writer,
            seed=0,
            key=key or f"ggik.{folder_name}",
            device=torch.device("cpu"),
        )

    yield make
    writer.close()


def figure_tags(ctx) -> list[str]:
    """Image tags read back from the event files the evaluator's writer wrote."""
    ctx.log.flush()
    acc = EventAccumulator(str(ctx.output_dir.parent / "tb"), size_guidance={"images": 0})
    acc.Reload()
    return acc.Tags()["images"]


def assert_error_stats(metrics: dict, prefix: str = "") -> None:
    for unit in ("pos_err_mm", "rot_err_deg"):
        m = {s: metrics[f"{prefix}{unit}_{s}"] for s in ("mean", "min", "max", "q1", "q3")}
        assert all(math.isfinite(v) and v >= 0 for v in m.values()), m
        assert m["min"] <= m["mean"] <= m["max"] and m["q1"] <= m["q3"]
    assert 0 <= metrics[f"{prefix}success_rate"] <= 1
    if "rot_err_deg_max" in metrics:
        assert metrics[f"{prefix}rot_err_deg_max"] <= 180 + 1e-9


# ----------------------------------------------------------------------------- statistics
def test_error_stats_match_a_hand_computation():
    err = torch.tensor([[1.0, 2.0, 3.0], [4.0, 6.0, 8.0], [0.0, 0.0, 3.0]])
    s = error_stats(err)
    # per-problem means 2, 6, 1; mins 1, 4, 0; maxes 3, 8, 3; quartiles of [1, 2, 6]
    assert s["mean"] == pytest.approx(3.0)
    assert s["min"] == pytest.approx(5 / 3)
    assert s["max"] == pytest.approx(14 / 3)
    assert s["q1"] == pytest.approx(1.5) and s["q3"] == pytest.approx(4.0)


def test_accuracy_stats_units_and_success():
    pos = torch.tensor([[0.0005, 0.004], [0.002, 0.003]])  # metres
    rot = torch.deg2rad(torch.tensor([[0.5, 0.2], [0.1, 3.0]]))
    s = accuracy_stats(pos, rot, pos_tol_mm=1.0, rot_tol_deg=1.0)
    assert s["pos_err_mm_mean"] == pytest.approx((2.25 + 2.5) / 2)
    assert s["rot_err_deg_max"] == pytest.approx((0.5 + 3.0) / 2)
    assert s["success_rate"] == 0.5  # only the first problem has a sample within 1 mm, 1 deg
    assert s["sample_success_rate"] == 0.25


def test_ours_and_the_authors_statistics_by_hand():
    """Both variants on 2 problems x 4 samples, every value computed by hand.

    Position (mm): [1, 2, 3, 4], [5, 6, 7, 100]; rotation (deg): [.1, .2, .3, 9], [.4, .5, .6, .7].
    0.99 quantiles over the 8 values (index 6.93 of the sorted values): position
    7 + 0.93 * 93 = 93.49, so the 100 mm sample goes; rotation .7 + 0.93 * 8.3 = 8.419, so the
    9 deg sample goes. The authors keep [1, 2, 3] / [.1, .2, .3] and [5, 6, 7] / [.4, .5, .6].
    """
    pos_mm = torch.tensor([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 100.0]], dtype=torch.float64)
    rot_deg = torch.tensor([[0.1, 0.2, 0.3, 9.0], [0.4, 0.5, 0.6, 0.7]], dtype=torch.float64)
    keep = authors_keep_mask(pos_mm, rot_deg)
    assert keep.tolist() == [[True, True, True, False], [True, True, True, False]]
    a = authors_error_stats(pos_mm, keep)
    # per problem: means 2, 6; mins 1, 5; maxes 3, 7; Q1 1.5, 5.5; Q3 2.5, 6.5
    assert a == pytest.approx({"mean": 4.0, "min": 3.0, "max": 5.0, "q1": 3.5, "q3": 4.5})

    s = accuracy_stats(pos_mm / 1000, torch.deg2rad(rot_deg), pos_tol_mm=1.0, rot_tol_deg=1.0)
    # ours, position: per-problem means 2.5, 29.5 -> quartiles 2.5 + {.25, .75} * 27
    ours_pos = {"mean": 16.0, "min": 3.0, "max": 52.0, "q1": 9.25, "q3": 22.75}
    # ours, rotation: per-problem means 2.4, 0.55 -> quartiles 0.55 + {.25, .75} * 1.85
    ours_rot = {"mean": 1.475, "min": 0.25, "max": 4.85, "q1": 1.0125, "q3": 1.9375}
    # the authors', rotation: means .2, .5; mins .1, .4; maxes .3, .6; Q1 .15, .45; Q3 .25, .55
    auth_rot = {"mean": 0.35, "min": 0.25, "max": 0.45, "q1": 0.3, "q3": 0.4}
    for k in ours_pos:
        assert s[f"pos_err_mm_{k}"] == pytest.approx(ours_pos[k])
        assert s[f"rot_err_deg_{k}"] == pytest.approx(ours_rot[k])
        assert s[f"pos_err_mm_authors_{k}"] == pytest.approx(a[k])
        assert s[f"rot_err_deg_authors_{k}"] == pytest.approx(auth_rot[k])
    assert s["authors_kept"] == pytest.approx(0.75)
    # success uses all samples: only (1 mm, .1 deg) is within 1 mm and 1 deg
    assert s["success_rate"] == 0.5 and s["sample_success_rate"] == 0.125
    row = table_row("r", s)
    cols = list(row)
    assert cols.index("rot_err_deg_Q3") < cols.index("pos_err_mm_authors_mean")
    assert row["pos_err_mm_Q1"] == pytest.approx(9.25)
    assert row["pos_err_mm_authors_Q1"] == pytest.approx(3.5)


def test_authors_statistics_skip_a_problem_with_no_kept_sample():
    err = torch.tensor([[1.0, 3.0], [50.0, 60.0]])
    keep = torch.tensor([[True, True], [False, False]])
    s = authors_error_stats(err, keep)
    assert s == pytest.approx({"mean": 2.0, "min": 1.0, "max": 3.0, "q1": 1.5, "q3": 2.5})


# ----------------------------------------------------------------------------- DBSCAN
def test_dbscan_counts_two_solutions_on_the_torus():
    gen = torch.Generator().manual_seed(0)
    a = torch.tensor([math.pi - 1e-4, 0.5, -1.0, 2.0, 0.0, 1.0])  # first angle at the seam
    b = torch.tensor([0.3, -0.5, 1.0, -2.0, 1.5, -1.0])
    noise = 1e-3 * torch.randn(20, 6, generator=gen)
    q = torch.cat([a + noise[:10], b + noise[10:]])
    q = torch.remainder(q + math.pi, 2 * math.pi) - math.pi  # half of cluster a wraps to -pi
    assert (q[:10, 0] < 0).any() and (q[:10, 0] > 0).any()
    assert count_clusters(q, 0.1) == 2
    assert count_clusters(q, 0.01) == 2
    assert count_clusters(q, 100.0) == 1
    assert count_clusters(q, 1e-7) == 20  # min_samples=1: every sample its own cluster
    with pytest.raises(ConfigError, match="eps"):
        count_clusters(q, 0.0)


# ----------------------------------------------------------------------------- evaluators
def test_accuracy_writes_tables_and_uses_held_out_problems(make_ctx):
    ctx = make_ctx("accuracy")
    metrics = Accuracy(num_problems=5, num_samples=4, keep=2)(ctx)
    assert_error_stats(metrics)
    assert_error_stats(metrics, "panda/")
    assert_error_stats(metrics, "random/")
    names = {p.name for p in ctx.output_dir.iterdir()}
    assert {"accuracy.csv", "accuracy.md", "accuracy_box.png"} <= names
    md = (ctx.output_dir / "accuracy.md").read_text()
    assert "| ur10 | 3 | 2 of 4 | val |" in md  # the 6 held-out problems split over 2 robots
    assert "| all |" in md and "panda (random q)" in md
    assert "eval/ggik.accuracy/accuracy_box" in figure_tags(ctx)
    # the sign test's counts, per robot and summed: every held-out problem is decided or tied
    for prefix in ("", "panda/", "ur10/"):
        ahead, behind = (
            metrics[f"{prefix}vs_random/problems_ahead"],
            metrics[f"{prefix}vs_random/problems_behind"],
        )
        assert metrics[f"{prefix}vs_random/problems_decided"] == ahead + behind
    assert metrics["vs_random/problems_decided"] <= 6
    assert (
        metrics["vs_random/problems_ahead"]
        == metrics["panda/vs_random/problems_ahead"] + metrics["ur10/vs_random/problems_ahead"]
    )


def test_generalization_flags_seen_robots_and_draws_random_ones(make_ctx):
    ctx = make_ctx("generalization")
    ev = Generalization(
        robots=["panda", "kuka"],
        random_robots=1,
        random_dof=[5],
        num_problems=2,
        num_samples=3,
        keep=3,
        baseline_random=False,
    )
    metrics = ev(ctx)
    assert metrics["seen_robots"] == 1.0  # panda is in the training data, kuka is not
    assert_error_stats(metrics, "kuka/")
    assert_error_stats(metrics, "random0-5dof/")
    md = (ctx.output_dir / "generalization.md").read_text()
    assert (
        "| panda | 2 | 3 of 3 | fresh | yes |" in md and "| kuka | 2 | 3 of 3 | fresh | no |" in md
    )


def test_joint_limits_shares(make_ctx):
    ctx = make_ctx("joint_limits")
    metrics = JointLimits(num_problems=3, num_samples=4, keep=4, max_points=50)(ctx)
    rates = [metrics[f"joint{j}/within_rate"] for j in range(1, 8)]
    assert all(0 <= r <= 1 for r in rates)
    assert metrics["within_limits_rate"] <= min(rates)
    assert metrics["max_violation_rad"] >= 0
    panda = robots.get("panda")
    width = (panda.upper - panda.lower) / (2 * math.pi)
    assert metrics["uniform_within_rate"] == pytest.approx(float(width.prod()))
    assert uniform_within_rate(robots.get("ur10")) == pytest.approx(1.0)
    assert {"joint_limits.csv", "joint_limits.md", "joint_limits.png"} <= {
        p.name for p in ctx.output_dir.iterdir()
    }
    assert "eval/ggik.joint_limits/joint_limits" in figure_tags(ctx)


def test_limits_are_checked_on_the_circle():
    lower = torch.tensor([-3.0718, -1.0], dtype=torch.float64)
    upper = torch.tensor([-0.0698, 1.0], dtype=torch.float64)
    q = torch.tensor([[-6.2, 0.5], [1.0 - 2 * math.pi, 7.0]], dtype=torch.float64)
    near = nearest_in_limits(q, lower, upper)
    # -6.2 is 0.083 rad: 0.15 past the upper limit, not 3.1 below the lower one
    torch.testing.assert_close(
        near[0], torch.tensor([-6.2 + 2 * math.pi, 0.5], dtype=torch.float64)
    )
    torch.testing.assert_close(
        near[1, 0], torch.tensor(1.0, dtype=torch.float64)
    )  # 1.07 above beats 2.21 below
    torch.testing.assert_close(near[1, 1], torch.tensor(7.0 - 2 * math.pi, dtype=torch.float64))


def test_multimodality_counts_and_figures(make_ctx):
    ctx = make_ctx("multimodality")
    ev = Multimodality(robot="ur10", num_problems=3, num_samples=6, scatter_samples=12)
    metrics = ev(ctx)
    for e in ("0.01", "0.1", "1"):
        assert 1 <= metrics[f"eps_{e}/clusters_mean"] <= 6
    # a larger radius never splits clusters
    assert metrics["eps_1/clusters_mean"] <= metrics["eps_0.1/clusters_mean"]
    assert metrics["eps_0.1/clusters_mean"] <= metrics["eps_0.01/clusters_mean"]
    counts = (ctx.output_dir / "cluster_counts.csv").read_text().splitlines()
    assert counts[0] == "problem,eps_0.01,eps_0.1,eps_1" and len(counts) == 4
    assert len((ctx.output_dir / "pairwise_samples.csv").read_text().splitlines()) == 13
    tags = figure_tags(ctx)
    assert {"eval/ggik.multimodality/clusters", "eval/ggik.multimodality/pairwise"} <= set(tags)


def test_timing_covers_every_point(make_ctx):
    ctx = make_ctx("timing")
    metrics = Timing(samples=[1, 3], dofs=[4, 6], repeats=2, warmup=0)(ctx)
    assert {f"dof{d}/n{n}/ms" for d in (4, 6) for n in (1, 3)} <= set(metrics)
    assert all(v > 0 and math.isfinite(v) for v in metrics.values())
    rows = (ctx.output_dir / "timing.csv").read_text().splitlines()
    assert len(rows) == 5 and (ctx.output_dir / "timing.png").is_file()


def test_refinement_local_solver_improves_ggik(make_ctx):
    ctx = make_ctx("refinement")
    ev = Refinement(robots=["ur10"], num_problems=3, num_samples=4, keep=2, local_iters=30)
    metrics = ev(ctx)
    for m in ("ggik", "local_ggik", "local_random"):
        assert_error_stats(metrics, f"{m}/")
        assert metrics[f"{m}/ms_per_solution_mean"] > 0
    # UR10 limits are the whole circle, so refinement starts from the samples themselves and
    # the solver only accepts steps that lower the error
    assert metrics["local_ggik/pos_err_mm_mean"] < metrics["ggik/pos_err_mm_mean"]
    md = (ctx.output_dir / "refinement.md").read_text()
    assert all(f"| {m} |" in md for m in ("ggik", "local+ggik", "local+random"))
    pair = "local_ggik_vs_random/problems_"
    assert metrics[pair + "decided"] == metrics[pair + "ahead"] + metrics[pair + "behind"] <= 3


def test_paired_counts_rank_lower_scores_first():
    from robossl_ggik.evaluators.table_statistics import paired_counts

    counts = paired_counts(
        torch.tensor([1.0, 2.0, 3.0, 4.0]), torch.tensor([2.0, 2.0, 1.0, 5.0]), "x/"
    )
    assert counts == {"x/problems_ahead": 2.0, "x/problems_behind": 1.0, "x/problems_decided": 3.0}


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("key", "node", "match"),
    [
        ("accuracy", {"num_problems": 0}, r"evaluators\.accuracy\.num_problems=0"),
        ("accuracy", {"problems": "vall"}, r"evaluators\.accuracy\.problems='vall'"),
        ("accuracy", {"num_samples": 4, "keep": 5}, "keep=5 must be at most num_samples=4"),
        ("accuracy", {"robots": ["r2d2"]}, "r2d2"),
        ("generalization", {"robots": [], "random_robots": 0}, "no test robots"),
        ("generalization", {"random_dof": [1]}, "random_dof"),
        ("multimodality", {"eps": [0.1, -1]}, "eps"),
        ("timing", {"dofs": [1]}, "dofs"),
        ("timing", {"samples": []}, "samples"),
        ("refinement", {"local_iters": -1}, "local_iters"),
        ("joint_limits", {"tol": -1.0}, "tol"),
        ("joint_limits", {"max_points": 2.5}, "max_points"),
    ],
)
def test_bad_config_is_a_config_error_from_the_core_builder(key, node, match):
    """What a user's typo meets: the real entry point built by ``robossl.build.build``."""
    where = f"evaluators.{key}"
    with pytest.raises(ConfigError, match=match):
        build("evaluator", {"name": f"ggik.{key}", **node}, where, {"seed": 0})


@pytest.mark.slow
def test_an_evaluator_of_another_chapter_is_refused_before_training(tmp_path):
    """The runner checks each evaluator's declared needs before any data or training."""
    robossl = Path(sys.executable).with_name("robossl")
    run_dir, cache = tmp_path / "run", tmp_path / "cache"
    args = [
        str(robossl),
        "experiment=ggik/quick",
        "evaluators=[ssm_prediction]",
        f"paths.cache_dir={cache}",
        f"hydra.run.dir={run_dir}",
    ]
    result = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0
    assert "`evaluators.ssm.prediction`" in result.stderr
    assert "robossl_ssm.latent.LatentSSM" in result.stderr
    assert "robossl_ggik.model.GGIK" in result.stderr and "Traceback" not in result.stderr
    assert not (run_dir / "checkpoints").exists() and not cache.exists()


# ----------------------------------------------------------------------------- order
def _run_all(make_ctx, keys: list[str], tag: str) -> dict[str, dict[str, float]]:
    """Each evaluator of ``keys`` in that order, sharing one model and dataset, as a run does."""
    evaluators = {
        "accuracy": Accuracy(num_problems=3, num_samples=4, keep=2),
        "joint_limits": JointLimits(num_problems=2, num_samples=3, keep=3, max_points=10),
        "multimodality": Multimodality(
            robot="ur10", num_problems=2, num_samples=4, scatter_samples=0
        ),
        "refinement": Refinement(
            robots=["ur10"], num_problems=2, num_samples=3, keep=2, local_iters=3
        ),
        "generalization": Generalization(
            robots=["kuka"],
            random_robots=1,
            random_dof=[4],
            num_problems=2,
            num_samples=3,
            keep=3,
            baseline_random=False,
        ),
    }
    out = {}
    for key in keys:
        metrics = evaluators[key](make_ctx(f"{tag}-{key}", key=key))
        out[key] = {k: v for k, v in metrics.items() if "ms_per_solution" not in k}
    return out


@pytest.mark.slow
def test_evaluators_give_the_same_metrics_in_any_order(make_ctx, model):
    keys = ["accuracy", "joint_limits", "multimodality", "refinement", "generalization"]
    before = {k: v.clone() for k, v in model.state_dict().items()}
    forward = _run_all(make_ctx, keys, "forward")
    backward = _run_all(make_ctx, keys[::-1], "backward")
    assert forward == backward
    assert not model.training  # no evaluator changed the shared model
    for key, value in model.state_dict().items():
        torch.testing.assert_close(value, before[key])


# ----------------------------------------------------------------------------- CLI
def test_quick_experiment_configs_run_end_to_end(tmp_path):
    """The real configs and entry points: a 1-epoch tiny ggik/quick run with its evaluators."""
    robossl = Path(sys.executable).with_name("robossl")
    run_dir = tmp_path / "run"
    args = [
        str(robossl),
        "experiment=ggik/quick",
        "dataset.num_train=16",
        "dataset.num_val=4",
        "dataset.batch_size=8",
        "model.hidden=8",
        "model.num_layers=1",
        "trainer.max_epochs=1",
        "evaluators.ggik.accuracy.num_problems=2",
        "evaluators.ggik.accuracy.num_samples=4",
        "evaluators.ggik.accuracy.keep=4",
        "evaluators.ggik.joint_limits.num_problems=2",
        "evaluators.ggik.joint_limits.num_samples=4",
        "evaluators.ggik.joint_limits.keep=4",
        "evaluators.ggik.refinement.num_problems=2",
        "evaluators.ggik.refinement.num_samples=4",
        "evaluators.ggik.refinement.keep=4",
        "evaluators.ggik.refinement.local_iters=3",
        f"paths.cache_dir={tmp_path / 'cache'}",
        f"hydra.run.dir={run_dir}",
    ]
    result = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert math.isfinite(metrics["eval/ggik.accuracy/pos_err_mm_mean"])
    assert 0 <= metrics["eval/ggik.joint_limits/within_limits_rate"] <= 1
    assert math.isfinite(metrics["eval/ggik.refinement/local_ggik/pos_err_mm_mean"])
    assert (run_dir / "ggik.accuracy" / "accuracy.md").is_file()
    assert (run_dir / "ggik.joint_limits" / "joint_limits.png").is_file()
