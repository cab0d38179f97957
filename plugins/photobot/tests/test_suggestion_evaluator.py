"""``photobot.suggestion`` on a gallery folder written here (small PNGs + README sidecars)."""

import csv
import json
import logging
import math

import cv2
import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl.evaluation import EvalContext
from robossl.validation import check_kwargs
from robossl_photobot.evaluators.suggestion import (
    SuggestionRecall,
    labelled_queries,
    recall_table,
)
from robossl_photobot.gallery import Gallery
from robossl_photobot.rerank import OfflineReranker
from robossl_photobot.retrieval import ReferenceIndex

CATALOGUE = ["mug", "book", "plate", "fork", "plant", "lamp"]
EMOTIONS = ["confident", "happy", "surprised"]


def write_gallery(folder, count=30, seed=0):
    """Photos of any size with sidecars as README specifies; one broken file, one text file."""
    gen = np.random.default_rng(seed)
    folder.mkdir()
    for i in range(count):
        h, w = int(gen.integers(24, 64)), int(gen.integers(24, 64))
        image = np.full((h, w, 3), gen.integers(0, 255, 3), np.uint8)
        cv2.rectangle(image, (2, 2), (w // 2, h // 2), (255, 255, 255), -1)
        objects = sorted(gen.choice(CATALOGUE, int(gen.integers(2, 5)), replace=False).tolist())
        name = f"photo_{i:02d}.png"
        cv2.imwrite(str(folder / name), image)
        sidecar = {
            "caption_inputs": {"objects": objects, "people": 1, "emotion": EMOTIONS[i % 3]},
            "ground_truth": {"T_world_camera": np.eye(4).tolist(), "K": np.eye(3).tolist()},
        }
        (folder / f"{name}.json").write_text(json.dumps(sidecar))
    (folder / "broken.png").write_bytes(b"not a png")
    (folder / "notes.txt").write_text("not an image")
    return folder


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    return write_gallery(tmp_path_factory.mktemp("g") / "gallery")


def context(tmp_path, key="suggestion"):
    out = tmp_path / key
    out.mkdir()
    return EvalContext(None, None, None, None, None, out, None, 7, key)


def test_a_missing_gallery_folder_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        SuggestionRecall(str(tmp_path / "nowhere"))(context(tmp_path))


def test_without_a_folder_or_a_cache_it_says_what_to_set(tmp_path):
    with pytest.raises(ConfigError, match="no `gallery` folder and no cache"):
        SuggestionRecall()(context(tmp_path))


def test_labelled_queries_come_from_held_out_photos(gallery):
    infos = [image.caption_inputs for image in Gallery(gallery)]
    infos = [*infos, {"objects": ["mug"], "people": 0, "emotion": "happy"}]  # no one to pose
    queries = labelled_queries(infos, 100, 2, np.random.default_rng(1))
    assert [q.held_out for q in queries] == list(range(30))
    for q in queries:
        assert q.emotion in q.query.text and q.query.people == 1
        assert len(q.query.objects) == 2 and set(q.query.objects) <= set(
            infos[q.held_out]["objects"]
        )


def test_recall_counts_only_other_photos_and_chance_is_hypergeometric():
    infos = [
        {"objects": ["mug"], "people": 1, "emotion": "happy"},
        {"objects": ["mug", "book"], "people": 1, "emotion": "happy"},
        {"objects": ["lamp"], "people": 1, "emotion": "surprised"},
        {"objects": ["lamp"], "people": 1, "emotion": "happy"},
        {"objects": ["plate"], "people": 1, "emotion": "confident"},
    ]
    index = ReferenceIndex.from_caption_inputs([f"{i}.png" for i in range(5)], infos)
    queries = labelled_queries(infos, 5, 1, np.random.default_rng(0))
    rows, unanswerable = recall_table(index, queries, {"offline": OfflineReranker()}, 4, 1)
    # photos 0/1 answer each other; 2 (surprised lamp) and 4 have no right other photo;
    # 3 (happy lamp) neither: its query's lamp is only in 2, which is surprised
    assert sorted(q.held_out for q in unanswerable) == [2, 3, 4]
    by_method = {r["method"]: r for r in rows}
    assert by_method["chance (random photos)"]["recall"] == pytest.approx(1 / 4)
    assert by_method["embedding@4"]["recall"] == 1.0  # the one right photo is among all 4
    assert by_method["embedding + offline re-rank"]["recall"] == 1.0
    assert all(r["queries"] == 2 for r in rows)


def test_evaluator_writes_the_table_and_returns_recall(gallery, tmp_path):
    kwargs = check_kwargs(
        SuggestionRecall,
        {"gallery": str(gallery), "num_queries": 30, "query_wording": "labels"},
        "e",
    )
    metrics = SuggestionRecall(**kwargs)(context(tmp_path))
    assert set(metrics) == {
        "recall_at_3/embedding",
        "recall_at_16/embedding",
        "recall_at_3/offline_rerank",
        "recall_at_3/chance",
        "queries",
        "unanswerable",
    }
    assert metrics["queries"] + metrics["unanswerable"] == 30
    assert metrics["recall_at_3/chance"] < metrics["recall_at_3/embedding"]
    assert metrics["recall_at_3/embedding"] <= metrics["recall_at_3/offline_rerank"]
    assert metrics["recall_at_3/offline_rerank"] <= metrics["recall_at_16/embedding"]
    rows = list(csv.DictReader((tmp_path / "suggestion" / "suggestion.csv").open()))
    assert [r["method"] for r in rows] == [
        "embedding",
        "embedding@16",
        "embedding + offline re-rank",
        "chance (random photos)",
    ]
    assert math.isclose(float(rows[2]["recall"]), metrics["recall_at_3/offline_rerank"])
    table = (tmp_path / "suggestion" / "suggestion.md").read_text()
    assert "recall@3 (exact 95 % interval) on" in table


def test_chat_row_falls_back_when_the_endpoint_is_down(gallery, tmp_path, caplog):
    """An endpoint that never answers gives no chat row: its queries are the fallback's row,
    under its own metric key, and equal the offline re-ranker's."""
    evaluator = SuggestionRecall(
        str(gallery),
        num_queries=3,
        base_url="http://127.0.0.1:9/v1",
        api_key_env=None,
        timeout_s=1.0,
    )
    metrics = evaluator(context(tmp_path))
    assert "recall_at_3/chat_rerank" not in metrics
    assert metrics["recall_at_3/chat_fallback_rerank"] == metrics["recall_at_3/offline_rerank"]
    rows = list(csv.DictReader((tmp_path / "suggestion" / "suggestion.csv").open()))
    assert "embedding + chat re-rank, fallback: offline" in [r["method"] for r in rows]
    warned = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert sum("not used" in r.getMessage() for r in warned) == metrics["queries"] > 0


def test_whole_scenes_are_held_out_and_queries_paraphrase():
    infos = [
        {"objects": ["mug", "book"], "people": 1, "emotion": "happy"},
        {"objects": ["mug", "book"], "people": 1, "emotion": "happy"},
        {"objects": ["mug"], "people": 1, "emotion": "happy"},
        {"objects": ["plant"], "people": 1, "emotion": "confident"},
    ]
    scenes = ["a", "a", "b", "c"]
    queries = labelled_queries(infos, 4, 2, np.random.default_rng(0), scenes, "paraphrase")
    assert len(queries) == 3  # one query per scene
    for q in queries:
        assert q.scene == frozenset(i for i, s in enumerate(scenes) if s == scenes[q.held_out])
        assert q.emotion not in q.query.text  # the mood in other words
        assert not set(q.query.objects) & {"mug", "book", "plant"}  # a detector's words
        assert set(q.objects) <= set(infos[q.held_out]["objects"])  # judged on the labels
    index = ReferenceIndex.from_caption_inputs([f"{i}.png" for i in range(4)], infos)
    rows, unanswerable = recall_table(index, queries, {"offline": OfflineReranker()}, 3, 1)
    # scene a's sibling is out of the index: its mug-and-book query has no right photo left
    assert any(q.held_out in (0, 1) and "book" in q.objects for q in unanswerable) or all(
        "book" not in q.objects for q in queries if q.held_out in (0, 1)
    )
    assert all(0 <= r["recall"] <= 1 for r in rows if r["queries"])


def test_bad_arguments_are_refused_before_running():
    with pytest.raises(ConfigError, match="num_queries"):
        check_kwargs(
            SuggestionRecall, {"gallery": "g", "num_queries": 0}, "evaluators.photobot.suggestion"
        )
    with pytest.raises(ConfigError, match="m_star=4 suggestions cannot come from m=3"):
        SuggestionRecall("g", m=3, m_star=4)
