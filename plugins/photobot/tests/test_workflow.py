"""The section 6.3 workflow as one command: query -> detection -> suggestion -> the person's
pose -> adjustment -> crop, through the real ``robossl photobot workflow``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robossl_photobot.entities.mannequin import JOINTS, pose_angles
from robossl_photobot.gallery import generate_gallery
from robossl_photobot.studio import make_studio
from robossl_photobot.workflow import detect, strike_pose


def test_the_detector_reads_the_segmentation_render_and_the_person_strikes_the_pose(tmp_path):
    env = make_studio(48, 3, scene="confident_human", width=64, ik_samples=2)
    env.reset()
    task, physics = env.task, env.physics
    objects, people = detect(task.view(physics))
    assert people == 1 and objects == ["plant"]
    gallery = generate_gallery(tmp_path / "g", 3, 32, seed=1)  # a confident person first
    photo = next(p for p in gallery if p.caption_inputs.get("people"))
    info = photo.caption_inputs
    pose = dict(info["pose"])
    wanted = pose_angles(info["emotion"], pose.pop("archetype"), pose)
    assert "struck the suggested photo's pose" in strike_pose(task, physics, photo)
    joints = [task.mannequin.joints[name] for name in JOINTS]
    np.testing.assert_allclose(physics.bind(joints).qpos, [wanted[j] for j in JOINTS])
    empty = make_studio(48, 3, scene="mug_and_book", width=64, ik_samples=2)
    assert strike_pose(empty.task, empty.physics, photo) == "no person in the scene"


def _workflow(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    robossl = Path(sys.executable).with_name("robossl")
    return subprocess.run(
        [str(robossl), "photobot", "workflow", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )


@pytest.mark.slow
def test_one_command_goes_from_a_query_to_a_cropped_photo_and_its_scores(tmp_path):
    small = ["--gallery-images", "6", "--image-size", "48", "--width", "64", "--steps", "2"]
    result = _workflow(
        tmp_path,
        "--scene",
        "confident_human",
        "--query",
        "a photo of me looking confident",
        "--out",
        str(tmp_path / "out"),
        "--matcher",
        "sift",
        "--cache-dir",
        str(tmp_path / "cache"),
        *small,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    out = json.loads((tmp_path / "out" / "workflow.json").read_text())
    assert out["detector"] == "segmentation render (a perfect detector)"
    assert out["detected"] == {"objects": ["plant"], "people": 1}
    assert out["reference"] == out["suggestions"][0] and len(out["suggestions"]) == 3
    assert out["person"].startswith("struck the suggested photo's pose")
    for photo in ("before (suggestion only)", "after (adjusted photo)"):
        scores = out["view_match"][photo]
        assert set(scores) >= {"keypoint_error_px", "pose_error_m", "layout_iou"}
        assert np.isfinite(scores["keypoint_error_px"]) and 0 <= scores["layout_iou"] <= 1
    assert (tmp_path / "out" / "workflow.png").stat().st_size > 10_000

    bad = _workflow(
        tmp_path,
        "--query",
        "x",
        "--out",
        str(tmp_path / "o2"),
        "--gallery",
        str(tmp_path / "no-such-gallery"),
        "--matcher",
        "sift",
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "no-such-gallery does not exist" in bad.stderr
    missing = _workflow(
        tmp_path,
        "--query",
        "x",
        "--out",
        str(tmp_path / "o3"),
        "--gallery",
        str(tmp_path / "cache"),
        "--dense-weights",
        str(tmp_path / "none.ckpt"),
    )
    assert missing.returncode == 2 and "dense_weights=" in missing.stderr
