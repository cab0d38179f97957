"""Gallery folders: generated round trip with ground truth, and the bad inputs a user brings."""

import json
import warnings

import cv2
import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl_photobot import camera as cam
from robossl_photobot.gallery import Gallery, generate_gallery


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("photos") / "gallery"
    return generate_gallery(folder, num_images=4, image_size=64, seed=5, views_per_scene=2)


def test_generated_gallery_round_trip(generated):
    assert len(generated) == 4
    assert not [p for p in generated.folder.parent.iterdir() if p.name.startswith(".")]  # no temp
    emotions = set()
    for image in generated:
        assert image.rgb().shape == (64, 64, 3) and (image.height, image.width) == (64, 64)
        inputs, truth = image.caption_inputs, image.ground_truth
        assert {"objects", "people", "emotion", "pose"} <= set(inputs)
        emotions.add(inputs["emotion"])
        K, T = np.array(truth["K"]), np.array(truth["T_world_camera"])
        assert np.allclose(K, cam.intrinsics(58.0, 64, 64))
        masks = image.masks()
        assert all(m.shape == (64, 64) and m.dtype == bool for m in masks.values())
        for name, point in truth["keypoints"].items():
            ((u, v),), _ = cam.project(np.array([point]), K, T)
            assert np.allclose([u, v], truth["keypoints_px"][name])
            category = "person" if name.startswith("person/") else name.rsplit("_", 1)[0]
            if truth["visible"][name]:  # the class mask holds the projected keypoint
                assert masks[category][round(v), round(u)]
    assert emotions == {"confident", "happy"}  # scenes cycle through the emotion categories


def test_generating_into_a_non_empty_folder_is_refused(generated):
    with pytest.raises(ConfigError, match="already exists"):
        generate_gallery(generated.folder, num_images=1, image_size=64)


def test_user_folder_with_bad_files_and_any_aspect(tmp_path):
    cv2.imwrite(str(tmp_path / "wide.jpg"), np.full((30, 90, 3), 200, np.uint8))
    cv2.imwrite(str(tmp_path / "tall.png"), np.full((70, 20), 50, np.uint8))  # greyscale
    (tmp_path / "tall.json").write_text(json.dumps({"caption_inputs": {"people": 2}}))
    (tmp_path / "notes.txt").write_text("not an image")
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    (tmp_path / "wide.json").write_text("{not json")
    with pytest.warns(UserWarning, match="skipped 3") as caught:
        gallery = Gallery(tmp_path)
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "broken.png" in message and "notes.txt" in message and "wide.json" in message
    assert [(i.name, i.height, i.width) for i in gallery] == [
        ("tall.png", 70, 20),
        ("wide.jpg", 30, 90),
    ]
    assert gallery[0].caption_inputs == {"people": 2} and gallery[0].ground_truth is None
    assert gallery[0].rgb().shape == (70, 20, 3) and gallery[1].caption_inputs == {}


def test_empty_or_missing_folder_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match=str(tmp_path)):
        Gallery(tmp_path)
    (tmp_path / "readme.md").write_text("no photos")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ConfigError, match="no readable image"):
            Gallery(tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        Gallery(tmp_path / "missing")


def test_bad_generation_arguments_are_refused(tmp_path):
    with pytest.raises(ConfigError):
        generate_gallery(tmp_path / "g", num_images=0)
