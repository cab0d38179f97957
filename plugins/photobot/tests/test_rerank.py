"""Re-rankers: the offline overlap score, and the chat endpoint against a real local server.

The server (stdlib ``http.server`` on 127.0.0.1, one thread) answers per path: well,
with nonsense of several kinds, an HTTP error, or only once the test lets it (after the
client's timeout, however slow the machine); a closed port stands for an endpoint that is
down. Every failure must end in the offline ranking, a note and a warning, within the
timeout, without the key anywhere.
"""

import json
import logging
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from robossl_photobot.rerank import (
    Candidate,
    ChatReranker,
    OfflineReranker,
    Query,
    Reranker,
    _public_url,
)

KEY = "sk-test-7f3a9c-secret"
#: Client timeout of the endpoints that answer at once: a hang guard, never reached.
PROMPT_S = 30.0


def candidate(index, objects, people, emotion, score):
    info = {"objects": objects, "people": people, "emotion": emotion}
    caption = f"{emotion} photo, {people} people, objects: {', '.join(objects)}"
    return Candidate(index, f"img{index}.png", caption, info, score)


CANDIDATES = [
    candidate(0, ["book"], 1, "happy", 0.80),
    candidate(1, ["mug", "plant"], 1, "happy", 0.70),
    candidate(2, ["mug"], 2, "confident", 0.75),
    candidate(3, ["mug", "plant"], 1, "surprised", 0.60),
    candidate(4, ["lamp"], 0, "happy", 0.50),
]


def test_offline_reranker_prefers_the_wanted_objects_people_and_named_emotion():
    reranker = OfflineReranker()
    assert isinstance(reranker, Reranker)
    query = Query("a happy photo next to the plants", ("mug",), 1)
    ranking = reranker.rerank(query, CANDIDATES, 3)
    # 1 has all of it; 0 (the named emotion, no object) and 3 (both objects, another
    # emotion) tie on overlap, and 0's higher cosine decides
    assert [p.candidate.index for p in ranking.picks] == [1, 0, 3]
    assert ranking.reranker == "offline" and ranking.note == ""
    why = ranking.picks[0].explanation
    assert "has mug, plant of the 2 objects wanted" in why
    assert "1 people, as the scene's 1" in why and "emotion 'happy' as asked" in why
    assert "has none of the 2 objects wanted (lacks mug, plant)" in ranking.picks[1].explanation


def test_offline_reranker_keeps_the_embedding_order_without_anything_to_match():
    ranking = OfflineReranker().rerank(Query(""), CANDIDATES, 4)
    assert [p.candidate.index for p in ranking.picks] == [0, 2, 1, 3]
    weightless = OfflineReranker(0, 0, 0, 0).rerank(Query("happy", ("lamp",), 0), CANDIDATES, 5)
    assert [p.candidate.index for p in weightless.picks] == [0, 1, 2, 3, 4]


class Endpoint(BaseHTTPRequestHandler):
    """Answers POST /<mode>/chat/completions; records each request on the server."""

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        self.server.requests.append((self.path, dict(self.headers), body))
        mode = self.path.split("/")[1]
        if mode == "slow":
            self.server.release.wait(timeout=60)  # set by the test once the client gave up
        if mode == "stall":
            self.server.never.wait(timeout=5)  # never set: past every client's deadline
        if mode == "error":
            self.send_response(500)
            self.end_headers()
            return
        payload = {
            "good": _chat(
                'Sure. {"picks": [{"id": 3, "why": "mug and plant"}, {"id": 1}, '
                '{"id": 3, "why": "again"}, {"id": 4, "why": "happy"}]}'
            ),
            "prose": _chat("I would pick the second and the fourth photo."),
            "range": _chat('{"picks": [{"id": 9, "why": "?"}, {"id": 1}, {"id": 2}]}'),
            "few": _chat('{"picks": [{"id": 1, "why": "only one"}]}'),
            "shape": json.dumps({"result": "ok"}),
            "html": "<html>busy</html>",
            "slow": _chat('{"picks": [{"id": 0}, {"id": 1}, {"id": 2}]}'),
            "stall": _chat('{"picks": [{"id": 0}, {"id": 1}, {"id": 2}]}'),
        }[mode]
        try:
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.end_headers()
            self.wfile.write(payload.encode())
        except (BrokenPipeError, ConnectionResetError):
            if mode not in ("slow", "stall"):  # their clients have given up: that is the point
                raise

    def log_message(self, *args):
        pass


def _chat(content):
    return json.dumps({"choices": [{"message": {"role": "assistant", "content": content}}]})


@pytest.fixture(scope="module")
def server():
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Endpoint)
    httpd.daemon_threads = True
    httpd.requests = []
    httpd.release = threading.Event()
    httpd.never = threading.Event()
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield httpd
    httpd.shutdown()
    httpd.server_close()


def url(server, mode):
    return f"http://127.0.0.1:{server.server_address[1]}/{mode}"


QUERY = Query("a happy photo", ("mug", "plant"), 1)


def test_chat_reranker_takes_the_endpoints_picks_and_reasons(server, monkeypatch):
    monkeypatch.setenv("PHOTOBOT_TEST_KEY", KEY)
    reranker = ChatReranker(url(server, "good"), "test-model", "PHOTOBOT_TEST_KEY", PROMPT_S)
    ranking = reranker.rerank(QUERY, CANDIDATES, 3)
    assert [p.candidate.index for p in ranking.picks] == [3, 1, 4]
    assert [p.explanation for p in ranking.picks] == [
        "mug and plant",
        "chosen by the model (no reason given)",
        "happy",
    ]
    assert ranking.reranker == "chat:test-model" and ranking.note == ""
    path, headers, body = server.requests[-1]
    assert path == "/good/chat/completions" and headers["Authorization"] == f"Bearer {KEY}"
    assert body["model"] == "test-model" and body["temperature"] == 0
    prompt = body["messages"][-1]["content"]
    assert "User request: a happy photo" in prompt and "Objects in view: mug, plant" in prompt
    assert all(f"{c.index}: {c.caption}" in prompt for c in CANDIDATES)
    assert "Choose the 3 captions" in prompt


@pytest.mark.parametrize(
    ("mode", "reason"),
    [
        ("prose", "no JSON object"),
        ("range", "is not a caption number 0..4"),
        ("few", "1 distinct picks, 3 asked for"),
        ("shape", "no choices[0].message.content"),
        ("html", "JSONDecodeError"),
        ("error", "HTTP Error 500"),
    ],
)
def test_nonsense_or_errors_fall_back_to_the_offline_ranking(
    server, monkeypatch, caplog, mode, reason
):
    monkeypatch.setenv("PHOTOBOT_TEST_KEY", KEY)
    ranking = ChatReranker(url(server, mode), "m", "PHOTOBOT_TEST_KEY", PROMPT_S).rerank(
        QUERY, CANDIDATES, 3
    )
    assert_fallback(ranking, caplog, reason)


def test_slow_endpoint_falls_back_within_the_timeout(server, monkeypatch, caplog):
    # The slow endpoint does answer, validly, but only once released: a fallback that says
    # "timed out" shows the re-ranker gave up at its 0.5 s deadline instead of waiting.
    monkeypatch.setenv("PHOTOBOT_TEST_KEY", KEY)
    try:
        ranking = ChatReranker(url(server, "slow"), "m", "PHOTOBOT_TEST_KEY", 0.5).rerank(
            QUERY, CANDIDATES, 3
        )
    finally:
        server.release.set()
    assert_fallback(ranking, caplog, "timed out")


def test_after_consecutive_timeouts_the_endpoint_is_not_asked_again(server, caplog):
    reranker = ChatReranker(url(server, "stall"), "m", None, 0.3, max_timeouts=2)
    before = len(server.requests)
    notes = [reranker.rerank(QUERY, CANDIDATES, 3).note for _ in range(4)]
    assert len(server.requests) - before == 2  # two timeouts, then no more asking
    assert all("timed out" in n for n in notes[:2])
    assert all("not asked: its last 2 requests timed out" in n for n in notes[2:])
    assert all(r.reranker == "offline" for r in [reranker.rerank(QUERY, CANDIDATES, 3)])


def test_endpoint_that_is_down_falls_back(monkeypatch, caplog):
    with socket.socket() as probe:  # a port nothing listens on once closed
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    monkeypatch.setenv("PHOTOBOT_TEST_KEY", KEY)
    reranker = ChatReranker(f"http://127.0.0.1:{port}/v1/", "m", "PHOTOBOT_TEST_KEY", PROMPT_S)
    assert_fallback(reranker.rerank(QUERY, CANDIDATES, 3), caplog, "Connection refused")


def test_missing_key_falls_back_without_a_request(server, monkeypatch, caplog):
    monkeypatch.delenv("PHOTOBOT_UNSET_KEY", raising=False)
    before = len(server.requests)
    ranking = ChatReranker(url(server, "good"), "m", "PHOTOBOT_UNSET_KEY").rerank(
        QUERY, CANDIDATES, 3
    )
    assert_fallback(ranking, caplog, "$PHOTOBOT_UNSET_KEY is not set")
    assert len(server.requests) == before


def test_endpoint_without_a_key_is_asked_without_authorization(server):
    ranking = ChatReranker(url(server, "good"), "m", api_key_env=None).rerank(QUERY, CANDIDATES, 2)
    assert [p.candidate.index for p in ranking.picks] == [3, 1]
    assert "Authorization" not in server.requests[-1][1]


def test_messages_never_show_url_credentials():
    assert (
        _public_url("https://user:pw@api.example.com:8443/v1") == "https://api.example.com:8443/v1"
    )


def assert_fallback(ranking, caplog, reason):
    offline = OfflineReranker().rerank(QUERY, CANDIDATES, 3)
    assert [p.candidate.index for p in ranking.picks] == [p.candidate.index for p in offline.picks]
    assert ranking.reranker == "offline"
    assert reason in ranking.note and "ranked by the offline re-ranker instead" in ranking.note
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any(ranking.note in w for w in warnings)
    shown = [ranking.note, *warnings, *(p.explanation for p in ranking.picks)]
    assert not any(KEY in text for text in shown)
