"""The view-adjustment evaluators on one small real pair: what they measure, and refusals."""

import csv
import dataclasses

import numpy as np
import pytest
from torch.utils.tensorboard import SummaryWriter

from robossl.errors import ConfigError
from robossl.evaluation import EvalContext
from robossl.sim import SimulatorSpec
from robossl.summary import summarise
from robossl.validation import check_kwargs
from robossl_photobot.evaluators.correspondences import CorrespondenceQuality
from robossl_photobot.evaluators.keypoints import KeypointCount
from robossl_photobot.evaluators.pairs import PairStudy, feature_matcher, make_pairs
from robossl_photobot.evaluators.ransac import RobustEstimators
from robossl_photobot.evaluators.view_match import ViewMatch, layout_iou
from robossl_photobot.studio import make_studio

#: a same-scene pair seen by the robot's own camera: a perfect adjustment scores 0 px
SMALL = PairStudy(
    num_pairs=1,
    presets=("mug_and_book",),
    cross_scene=False,
    image_size=64,
    width=80,
    reference_size=64,
    reference_width=64,
    reference_fovy=58.0,
    reference_offset_m=0.12,
    reference_angle_deg=8.0,
    oracle_noise_px=0.0,
)
STUDIO = SimulatorSpec.of(make_studio, ik_samples=16)


def context(tmp_path, key, simulator=STUDIO):
    out = tmp_path / key
    out.mkdir()
    return EvalContext(
        None, None, None, simulator, None, out, SummaryWriter(str(tmp_path / "tb")), 3, key
    )


@pytest.mark.slow
def test_ransac_magsac_converge_where_plain_epnp_is_thrown_off(tmp_path):
    evaluator = RobustEstimators(repeats=1, steps=3, taus=[10.0], study=SMALL)
    metrics = evaluator(context(tmp_path, "ransac"))
    assert metrics["initial_px"] > 5
    # same-scene oracle matches, 30 % outliers: robust PnP lands on the reference's pose
    assert metrics["final_px/magsac_50"] < 0.5 and metrics["final_px/ransac_10"] < 0.5
    # plain EPnP is thrown off by the outliers: its poses leave the workspace, where the
    # robot does not move (section 6.4.2), or move it the wrong way
    assert metrics["final_px/none"] >= metrics["initial_px"] - 1e-9
    rows = list(csv.DictReader((tmp_path / "ransac" / "ransac.csv").open()))
    overall = [r for r in rows if r["scene"] == "all"]
    assert [r["estimator"] for r in overall[::4]] == ["none", "ransac_10", "magsac_50"]
    assert {r["scene"] for r in rows} == {"all", "mug_and_book"}
    assert metrics["scene_final_px/mug_and_book/magsac_50"] == metrics["final_px/magsac_50"]
    # the summary's headline shows the estimators, not every scene of each
    headline = [name for name, _, _ in summarise("ransac", evaluator, metrics).headline]
    assert all(name.count("/") <= 1 for name in headline), headline
    assert "final_px/magsac_50" in headline
    assert {"ransac.png", "example.png", "ransac.md"} <= {
        p.name for p in (tmp_path / "ransac").iterdir()
    }


def test_thresholds_are_restated_for_the_render_width():
    study = PairStudy(width=128)
    scaled = RobustEstimators(taus=[50.0], study=study).settings()
    assert [s.estimator for s in scaled[1:]] == [("ransac", 10.0), ("magsac", 10.0)]
    kept = RobustEstimators(taus=[50.0], study=study, scale_thresholds=False).settings()
    assert [s.estimator for s in kept[1:]] == [("ransac", 50.0), ("magsac", 50.0)]
    assert (
        [s.label for s in scaled] == [s.label for s in kept] == ["none", "ransac_50", "magsac_50"]
    )


@pytest.mark.slow
def test_keypoints_table_has_every_k_and_step(tmp_path):
    metrics = KeypointCount(ks=[6, 20], repeats=1, steps=2, study=SMALL)(context(tmp_path, "kp"))
    rows = [r for r in csv.DictReader((tmp_path / "kp" / "keypoints.csv").open())]
    rows = [r for r in rows if r["scene"] == "all"]
    assert [(r["k"], r["step"]) for r in rows] == [
        (f"k={k}", str(s)) for k in (6, 20) for s in range(3)
    ]
    assert metrics["final_px/k20"] < metrics["initial_px"]


@pytest.mark.slow
def test_view_match_final_photo_beats_the_suggestion_only_view(tmp_path):
    two = dataclasses.replace(SMALL, num_pairs=2)
    metrics = ViewMatch(matchers=["oracle", "sift"], steps=3, study=two)(context(tmp_path, "vm"))
    assert metrics["final/oracle/pose_error_m"] < 0.01 < metrics["initial/pose_error_m"]
    assert metrics["final/oracle/layout_iou"] > 0.9 > metrics["initial/layout_iou"]
    assert "final/sift/keypoint_error_px" in metrics and "sign_p/sift/keypoint_error_px" in metrics
    assert (tmp_path / "vm" / "oracle.png").is_file() and (tmp_path / "vm" / "sift.png").is_file()
    tests = list(csv.DictReader((tmp_path / "vm" / "view_match_tests.csv").open()))
    assert {r["matcher"] for r in tests} == {"oracle", "sift"}
    assert {r["verdict"] for r in tests} <= {"better", "worse", "unresolved"}


def test_the_evaluators_refuse_a_run_without_a_simulator(tmp_path):
    with pytest.raises(ConfigError, match="simulator=photobot_studio"):
        ViewMatch(study=SMALL)(context(tmp_path, "vm", simulator=None))


def test_a_pair_with_no_reachable_reference_is_redrawn_then_refused_in_one_error():
    """A reference 3 m from home is out of every arm's reach: after SCENE_DRAWS pairs of
    studios the study stops with one error naming the pair and the settings to lower."""
    with pytest.raises(ConfigError, match=r"pair 0 \(mug_and_book\).*4 pairs of studios"):
        make_pairs(
            make_studio,
            1,
            0,
            image_size=32,
            width=32,
            reference_size=32,
            reference_width=32,
            offset_m=3.0,
            presets=["mug_and_book"],
        )


def test_layout_iou_is_one_for_the_reference_itself_and_drops_when_shifted():
    pair = make_pairs(
        make_studio,
        1,
        0,
        cross_scene=False,
        image_size=48,
        width=48,
        reference_size=48,
        reference_width=48,
        reference_fovy=None,
        offset_m=0.1,
        angle_deg=5.0,
        presets=["mug_and_book"],
    )[0]
    reference = pair.reference
    assert layout_iou(reference, reference, (0, 0, 48, 48)) == pytest.approx(1.0)
    shifted = type(reference)(
        reference.rgb,
        reference.depth,
        np.roll(reference.segmentation, 12, axis=1),
        reference.names,
        reference.T_world_camera,
    )
    assert layout_iou(reference, shifted, (0, 0, 48, 48)) < 0.8


def test_bad_arguments_are_refused_before_running(tmp_path):
    with pytest.raises(ConfigError, match="matcher"):
        check_kwargs(RobustEstimators, {"study": {"matcher": "orb"}}, "evaluators.photobot.ransac")
    with pytest.raises(ConfigError, match="outlier_rate"):
        check_kwargs(
            KeypointCount, {"study": {"outlier_rate": 1.5}}, "evaluators.photobot.keypoints"
        )
    with pytest.raises(ConfigError, match="ks"):
        check_kwargs(KeypointCount, {"ks": [3]}, "evaluators.photobot.keypoints")
    with pytest.raises(ConfigError, match="no such file"):
        feature_matcher("dino", str(tmp_path / "missing.pth"), 64, 0)


@pytest.mark.slow
def test_correspondence_quality_scores_the_oracle_as_perfect(tmp_path):
    metrics = CorrespondenceQuality(matchers=["oracle", "sift"], num_pairs=1, study=SMALL)(
        context(tmp_path, "cq")
    )
    assert metrics["same/oracle"] == metrics["cross/oracle"] == 1.0
    assert 0 < metrics["same/sift"] <= 1
    rows = list(csv.DictReader((tmp_path / "cq" / "correspondences.csv").open()))
    for row in rows:  # pooled share and its binomial standard error beside the mean
        p, n = float(row["pooled"]), int(row["matches_scored"])
        assert float(row["binomial_se"]) == pytest.approx(np.sqrt(p * (1 - p) / n))
    oracle = [r for r in rows if r["matcher"] == "oracle"]
    assert [float(r["pooled"]) for r in oracle] == [1.0, 1.0]


def test_missing_dense_weights_are_refused_when_the_evaluator_is_built(tmp_path):
    """Not after the matchers before it have run (minutes of SIFT and DINO lost)."""
    from robossl_photobot.evaluators.pairs import PairStudy
    from robossl_photobot.evaluators.ransac import RobustEstimators
    from robossl_photobot.evaluators.view_match import ViewMatch

    absent = str(tmp_path / "absent.ckpt")
    with pytest.raises(ConfigError, match="no such file"):
        ViewMatch(matchers=["sift", "dense"], study=PairStudy(dense_weights=absent))
    with pytest.raises(ConfigError, match="no such file"):
        RobustEstimators(study=PairStudy(matcher="dense", dense_weights=absent))
    ViewMatch(matchers=["sift"], study=PairStudy(dense_weights=absent))  # not needed: fine
