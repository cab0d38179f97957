"""The semantic oracle's truth on real studio pairs: only objects and people, the same part
across instances and rooms, and structured outliers on the wrong instance."""

import numpy as np
import pytest

from robossl_photobot.evaluators.pairs import _grid, make_pairs, oracle_decoys, true_matches
from robossl_photobot.pnp import pad_reference
from robossl_photobot.studio import make_studio


def _varied(**kwargs):
    return make_studio(vary=True, ik_samples=16, **kwargs)


def _pair(preset, cross_scene=True, studio=_varied, seed=0):
    pair = make_pairs(studio, 1, seed, cross_scene=cross_scene, presets=[preset])[0]
    pair.restart()
    view = pair.task.view(pair.physics)
    return pair, view, pad_reference(pair.reference.rgb, *view.rgb.shape[:2])


def _segment_names(pair, padded, points):
    """The reference's segment class at padded-reference pixels."""
    x0, y0, _, _ = padded.box
    ref = np.round((points - [x0, y0] + 0.5) / padded.scale - 0.5).astype(int)
    ref = np.clip(ref, 0, np.array(pair.reference.segmentation.shape[::-1]) - 1)
    ids = pair.reference.segmentation[ref[:, 1], ref[:, 0]]
    return [pair.reference.names[int(i)] for i in ids]


@pytest.mark.slow
def test_cross_scene_truth_is_on_subjects_only_and_lands_on_the_same_class():
    pair, view, padded = _pair("mug_and_book_distractors")
    grid = _grid(padded.box)
    where = true_matches(pair, padded, grid)
    known = np.isfinite(where).all(1)
    assert known.sum() > 20
    names = _segment_names(pair, padded, grid[known])
    assert set(names) <= {"mug", "book"}  # no wall, floor, table, clutter
    seen = np.round(where[known]).astype(int)
    landed = [view.names[int(view.segmentation[v, u])] for u, v in seen]
    assert np.mean([a == b for a, b in zip(names, landed, strict=True)]) > 0.95


@pytest.mark.slow
def test_same_scene_semantic_truth_is_the_geometric_one():
    pair, view, padded = _pair("plate_and_utensils", cross_scene=False, studio=make_studio)
    grid = _grid(padded.box)
    where = true_matches(pair, padded, grid)
    known = np.isfinite(where).all(1)
    x0, y0, _, _ = padded.box
    ref_px = (grid[known] - [x0, y0] + 0.5) / padded.scale - 0.5
    assert pair.reference_K[0, 0] != pair.task.intrinsics()[0, 0]  # other intrinsics
    world_truth = _geometric(pair, ref_px, view)
    close = np.linalg.norm(where[known] - world_truth, axis=1) < 0.5
    assert known.sum() > 20 and close.mean() > 0.95


def _geometric(pair, ref_px, view):
    from robossl_photobot.camera import back_project, project, sample_depth

    z = sample_depth(pair.reference.depth, ref_px)
    world = back_project(ref_px, z, pair.reference_K, pair.reference.T_world_camera)
    return project(world, pair.task.intrinsics(), view.T_world_camera)[0]


@pytest.mark.slow
def test_decoys_put_a_mugs_points_on_the_other_mug():
    pair, view, padded = _pair("mug_and_book_distractors", seed=1)
    grid = _grid(padded.box)
    on_mug = np.array([n == "mug" for n in _segment_names(pair, padded, grid)])
    decoys = oracle_decoys(pair, padded, seed=0)(grid[on_mug])
    truth = true_matches(pair, padded, grid[on_mug])
    placed = np.isfinite(decoys).all(1)
    assert placed.sum() > 5
    seen = np.round(decoys[placed]).astype(int)
    assert all(view.names[int(view.segmentation[v, u])] == "mug" for u, v in seen)
    both = placed & np.isfinite(truth).all(1)
    assert (np.linalg.norm(decoys[both] - truth[both], axis=1) > 5).all()  # another mug
