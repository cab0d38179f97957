"""The offline captioner writes the paper's caption (description, objects, people, metadata)."""

import numpy as np

from robossl_photobot.captions import Captioner, DetectorCaptioner, normalise_name, scene_text


def test_caption_holds_every_input_in_the_papers_order():
    info = {
        "description": "A woman at a desk.",
        "objects": ["Coffee_Mug", "book"],
        "people": 1,
        "emotion": "happy",
        "pose": "arms up",
        "score": [1, 2],  # not text: left out
    }
    text = DetectorCaptioner().caption(np.zeros((4, 6, 3), np.uint8), info)
    assert text == (
        "A woman at a desk. A photo of one person looking happy with a coffee mug and a book. "
        "Objects: coffee mug, book. People count: 1. Emotion: happy. Pose: arms up."
    )


def test_caption_of_sparse_inputs_still_says_what_is_known():
    captioner = DetectorCaptioner()
    assert isinstance(captioner, Captioner)
    assert captioner.caption(None, {}) == "A photo of a scene. Objects: none."
    assert captioner.caption(None, {"people": 0, "emotion": "calm"}) == (
        "A photo of a scene with no people with a calm mood. Objects: none. People count: 0. "
        "Emotion: calm."
    )
    assert "3 people looking surprised with a plate." in captioner.caption(
        None, {"people": 3, "emotion": "surprised", "objects": ["plate"]}
    )


def test_scene_text_words_the_prompt_like_a_caption():
    assert scene_text(" a happy photo ", ["Mug", "potted-plant"], 1) == (
        "a happy photo. Objects: mug, potted plant. People count: 1."
    )
    assert scene_text("", [], None) == ""
    assert normalise_name("  Wine_Glass ") == "wine glass"
