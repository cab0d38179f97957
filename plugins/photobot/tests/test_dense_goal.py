"""``plugins/photobot/scripts/dense_goal.py`` reads each matcher's own rows of one view_match
run: the oracle's rows (view_match runs several matchers on the same pairs) are never read as
the learned matcher's."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "dense_goal.py"
FIELDS = ["matcher", "scene", "pair", "photo", "pose_error_m", "pose_error_deg", "layout_iou",
          "keypoint_error_px"]  # fmt: skip


@pytest.fixture(scope="module")
def dense_goal():
    spec = importlib.util.spec_from_file_location("dense_goal", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_run(folder: Path, finals: dict[str, tuple[float, float]]) -> Path:
    """A view_match.csv of two pairs: ``finals[matcher]`` are its final errors per pair."""
    table = folder / "photobot.view_match" / "view_match.csv"
    table.parent.mkdir(parents=True)
    with table.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, FIELDS)
        writer.writeheader()
        for matcher, errors in finals.items():
            for index, final in enumerate(errors):
                pair = f"mug_and_book/{index}"
                for photo, px in (("initial", 30.0), ("final", final)):
                    writer.writerow(
                        dict(
                            matcher=matcher,
                            scene="mug_and_book",
                            pair=pair,
                            photo=photo,
                            pose_error_m=0.2,
                            pose_error_deg=15.0,
                            layout_iou=0.1,
                            keypoint_error_px=px,
                        )  # fmt: skip
                    )
    return folder


def test_each_matcher_is_read_from_its_own_rows(dense_goal, tmp_path):
    run = write_run(tmp_path, {"sift": (30.0, 30.0), "dense": (40.0, 20.0), "oracle": (2.0, 4.0)})
    assert [e["final"] for e in dense_goal.read(str(run), "dense").values()] == [40.0, 20.0]
    assert [e["final"] for e in dense_goal.read(str(run), "oracle").values()] == [2.0, 4.0]


def test_the_comparison_is_the_dense_matcher_against_the_oracle(dense_goal, tmp_path, capsys):
    dense_goal.compare(write_run(tmp_path, {"dense": (40.0, 20.0), "oracle": (2.0, 4.0)}))
    out = capsys.readouterr().out
    assert "mean initial 30.00 px, mean final 30.00 px; pairs improved 1, worsened 1" in out
    assert "mean final 30.00 vs 3.00 px on 2 shared pairs, ratio 10.00" in out


def test_a_run_without_the_dense_matcher_is_refused(dense_goal, tmp_path):
    run = write_run(tmp_path, {"sift": (30.0, 30.0), "oracle": (2.0, 4.0)})
    with pytest.raises(SystemExit, match="no rows of the 'dense' matcher"):
        dense_goal.read(str(run), "dense")


def test_two_runs_are_paired_on_the_pairs_both_scored(dense_goal, tmp_path, capsys):
    privileged = write_run(tmp_path / "a", {"dense_privileged": (10.0, 20.0), "oracle": (2.0, 4.0)})
    plain = write_run(tmp_path / "b", {"dense": (40.0, 20.0), "oracle": (2.0, 4.0)})
    dense_goal.against(privileged, "dense_privileged", f"{plain}:dense")
    out = capsys.readouterr().out
    assert (
        "all: dense_privileged 15.00 px against dense 30.00 px on 2 pairs; better on 1, worse on 0"
        in out
    )
    assert "people: dense_privileged" in out and "objects:" in out
    with pytest.raises(SystemExit, match="RUN:MATCHER"):
        dense_goal.against(privileged, "dense_privileged", str(plain))
