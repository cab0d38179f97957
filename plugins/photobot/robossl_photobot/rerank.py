"""Re-ranking the m coarse matches to m* suggestions, each with an explanation (6.3.2).

The sentence transformer ranks captions only coarsely, so the paper hands the top m to
GPT-4 and asks for the m* most relevant with reasons. :class:`ChatReranker` does that with
any OpenAI-compatible chat endpoint; :class:`OfflineReranker` is the default without one
(object and people-count overlap with the query, plus the embedding score). An endpoint
that is down, slow or answers nonsense never stops a suggestion: the offline re-ranker
takes over and the ranking says why (:attr:`Ranking.note`, and a logged warning).
"""

from __future__ import annotations

import http.client
import json
import logging
import os
import re
import time
import urllib.parse
import urllib.request
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from robossl.validation import NonNegativeFloat, PositiveFloat, PositiveInt
from robossl_photobot.captions import normalise_name

__all__ = ["Candidate", "ChatReranker", "OfflineReranker", "Pick", "Query", "Ranking", "Reranker"]

log = logging.getLogger(__name__)

#: an answer larger than this is not a list of three picks
_MAX_RESPONSE_BYTES = 1 << 20


@dataclass(frozen=True)
class Query:
    """What the user asked (``text``) and what the camera sees (``objects``, ``people``)."""

    text: str
    objects: tuple[str, ...] = ()
    people: int | None = None


@dataclass(frozen=True)
class Candidate:
    """One of the top-m gallery photos: its position in the gallery, caption and cosine."""

    index: int
    name: str
    caption: str
    info: Mapping[str, Any]
    score: float


@dataclass(frozen=True)
class Pick:
    candidate: Candidate
    explanation: str


@dataclass(frozen=True)
class Ranking:
    """The m* picks, best first; ``reranker`` says who ranked, ``note`` any fallback."""

    picks: list[Pick]
    reranker: str
    note: str = ""


@runtime_checkable
class Reranker(Protocol):
    """Chooses ``m_star`` of the coarse ``candidates`` (cosine order) for ``query``."""

    def rerank(self, query: Query, candidates: Sequence[Candidate], m_star: int) -> Ranking: ...


class OfflineReranker:
    """Overlap of objects, people count and named metadata with the query, plus the cosine.

    Score = ``object_weight`` x share of the wanted objects (those in view and those the
    query names) the photo has + ``people_weight`` x (same people count) +
    ``metadata_weight`` x share of the photo's metadata words (e.g. its emotion) the query
    names + ``embedding_weight`` x cosine. Ties keep the embedding's order.
    """

    name = "offline"

    def __init__(
        self,
        object_weight: NonNegativeFloat = 1.0,
        people_weight: NonNegativeFloat = 0.5,
        metadata_weight: NonNegativeFloat = 1.0,
        embedding_weight: NonNegativeFloat = 1.0,
    ):
        self.weights = (object_weight, people_weight, metadata_weight, embedding_weight)

    def rerank(self, query: Query, candidates: Sequence[Candidate], m_star: int) -> Ranking:
        words = _words(query.text)
        known = {normalise_name(o) for c in candidates for o in c.info.get("objects", ())}
        wanted = {normalise_name(o) for o in query.objects} | {o for o in known if _names(o, words)}
        scored = [(self._score(query, c, words, wanted), c) for c in candidates]
        order = sorted(range(len(scored)), key=lambda i: -scored[i][0][0])
        picks = [Pick(scored[i][1], scored[i][0][1]) for i in order[:m_star]]
        return Ranking(picks, self.name)

    def _score(self, query: Query, c: Candidate, words: set[str], wanted: set[str]):
        w_obj, w_people, w_meta, w_emb = self.weights
        have = {normalise_name(o) for o in c.info.get("objects", ())}
        reasons, score = [], w_emb * c.score
        if wanted:
            hits = sorted(wanted & have)
            score += w_obj * len(hits) / len(wanted)
            missing = sorted(wanted - have)
            reasons.append(
                f"has {', '.join(hits) if hits else 'none'} of the {len(wanted)} objects wanted"
                + (f" (lacks {', '.join(missing)})" if missing else "")
            )
        people = c.info.get("people")
        if query.people is not None and people is not None:
            same = int(people) == int(query.people)
            score += w_people * same
            reasons.append(
                f"{int(people)} people, {'as' if same else 'unlike'} the scene's {query.people}"
            )
        meta = [
            (k, normalise_name(v))
            for k, v in c.info.items()
            if k not in ("objects", "people", "description") and isinstance(v, str) and v.strip()
        ]
        named = [(k, v) for k, v in meta if _names(v, words)]
        if meta:
            score += w_meta * len(named) / len(meta)
        reasons.extend(f"{k} '{v}' as asked" for k, v in named)
        reasons.append(f"caption similarity {c.score:.2f}")
        return score, "; ".join(reasons)


class ChatReranker:
    """The paper's GPT-4 step through any OpenAI-compatible ``/chat/completions`` endpoint.

    The key is read from the environment variable *named* ``api_key_env`` at each request
    (None: the endpoint needs none); it is sent only in the Authorization header and never
    stored, logged or put in a message. One request per ranking with a total deadline of
    ``timeout_s``; any failure falls back to ``fallback`` (the offline re-ranker), and the
    :class:`Ranking` names who ranked. After ``max_timeouts`` consecutive timeouts the
    endpoint is taken to be down and not asked again (each ask would wait ``timeout_s``):
    every later ranking is the fallback's, saying so.
    """

    def __init__(
        self,
        base_url: str,
        model: str = "gpt-4",
        api_key_env: str | None = "OPENAI_API_KEY",
        timeout_s: PositiveFloat = 20.0,
        fallback: Reranker | None = None,
        max_timeouts: PositiveInt = 3,
    ):
        self.base_url = base_url.rstrip("/")
        self.max_timeouts = max_timeouts
        self.timeouts_in_a_row = 0
        self.model = model
        self.api_key_env = api_key_env
        self.timeout_s = timeout_s
        self.fallback = fallback or OfflineReranker()
        self.name = f"chat:{model}"

    def rerank(self, query: Query, candidates: Sequence[Candidate], m_star: int) -> Ranking:
        want = min(m_star, len(candidates))
        key = os.environ.get(self.api_key_env, "") if self.api_key_env else ""
        if self.api_key_env and not key:
            return self._fall_back(query, candidates, m_star, f"${self.api_key_env} is not set")
        if self.timeouts_in_a_row >= self.max_timeouts:
            reason = f"not asked: its last {self.timeouts_in_a_row} requests timed out"
            return self._fall_back(query, candidates, m_star, reason)
        try:
            content = self._ask(_prompt(query, candidates, want), key)
            picks = _parse_picks(content, candidates, want)
        except (OSError, http.client.HTTPException, ValueError) as exc:
            self.timeouts_in_a_row = self.timeouts_in_a_row + 1 if _timed_out(exc) else 0
            reason = _redact(f"{type(exc).__name__}: {exc}", key)
            return self._fall_back(query, candidates, m_star, reason)
        self.timeouts_in_a_row = 0
        return Ranking(picks, self.name)

    def _ask(self, messages: list[dict[str, str]], key: str) -> str:
        body = json.dumps({"model": self.model, "messages": messages, "temperature": 0})
        headers = {"Content-Type": "application/json"}
        if key:
            headers["Authorization"] = f"Bearer {key}"
        request = urllib.request.Request(
            f"{self.base_url}/chat/completions", data=body.encode(), headers=headers, method="POST"
        )
        deadline = time.monotonic() + self.timeout_s
        with urllib.request.urlopen(request, timeout=self.timeout_s) as response:
            raw = _read_until(response, deadline, self.timeout_s)
        reply = json.loads(raw.decode("utf-8"))
        try:
            return str(reply["choices"][0]["message"]["content"])
        except (KeyError, IndexError, TypeError) as exc:
            raise ValueError(f"no choices[0].message.content in the reply ({exc!r})") from None

    def _fall_back(self, query: Query, candidates, m_star: int, reason: str) -> Ranking:
        note = (
            f"re-rank endpoint {_public_url(self.base_url)} not used ({reason}); "
            f"ranked by the {getattr(self.fallback, 'name', 'fallback')} re-ranker instead"
        )
        log.warning("PhotoBot suggestion: %s", note)
        ranking = self.fallback.rerank(query, candidates, m_star)
        return Ranking(ranking.picks, ranking.reranker, note)


def _prompt(query: Query, candidates: Sequence[Candidate], want: int) -> list[dict[str, str]]:
    """The paper's request: the user prompt and the m captions; ask for m* with reasons."""
    scene = [f"User request: {query.text.strip() or '(none)'}"]
    scene.append(f"Objects in view: {', '.join(query.objects) or '(none detected)'}")
    if query.people is not None:
        scene.append(f"People in view: {query.people}")
    listing = "\n".join(f"{i}: {c.caption}" for i, c in enumerate(candidates))
    system = (
        "You choose reference photos for a robot photographer. Reply with JSON only: "
        '{"picks": [{"id": <caption number>, "why": "<one sentence>"}, ...]}, best first.'
    )
    user = (
        "\n".join(scene)
        + f"\n\nGallery captions:\n{listing}\n\nChoose the {want} captions that best fit the "
        "request and the scene, and explain each choice."
    )
    return [{"role": "system", "content": system}, {"role": "user", "content": user}]


def _parse_picks(content: str, candidates: Sequence[Candidate], want: int) -> list[Pick]:
    """``want`` distinct, in-range picks from the model's JSON, or ValueError (nonsense)."""
    start, end = content.find("{"), content.rfind("}")
    if start < 0 or end < start:
        raise ValueError(f"the answer holds no JSON object: {content[:80]!r}")
    picks = json.loads(content[start : end + 1]).get("picks")
    if not isinstance(picks, list):
        raise ValueError("the answer's JSON has no list 'picks'")
    chosen: list[Pick] = []
    for item in picks:
        index = item.get("id") if isinstance(item, dict) else None
        if (
            isinstance(index, bool)
            or not isinstance(index, int)
            or not 0 <= index < len(candidates)
        ):
            raise ValueError(f"pick {item!r} is not a caption number 0..{len(candidates) - 1}")
        if index not in {p.candidate.index for p in chosen} and len(chosen) < want:
            why = str(item.get("why", "")).strip() or "chosen by the model (no reason given)"
            chosen.append(Pick(candidates[index], why))
    if len(chosen) < want:
        raise ValueError(f"{len(chosen)} distinct picks, {want} asked for")
    return chosen


def _timed_out(exc: BaseException) -> bool:
    """Whether a request failed by running out of time (urllib wraps a connect timeout)."""
    reason = getattr(exc, "reason", None)
    return isinstance(exc, TimeoutError) or isinstance(reason, TimeoutError)


def _read_until(response: Any, deadline: float, timeout_s: float) -> bytes:
    """The body, in chunks, failing past ``deadline`` (a server that trickles bytes)."""
    chunks, size = [], 0
    while chunk := response.read(65536):
        chunks.append(chunk)
        size += len(chunk)
        if time.monotonic() > deadline:
            raise TimeoutError(f"the answer took longer than {timeout_s:g} s")
        if size > _MAX_RESPONSE_BYTES:
            raise ValueError(f"the answer is larger than {_MAX_RESPONSE_BYTES} bytes")
    return b"".join(chunks)


def _words(text: str) -> set[str]:
    """Lower-case words, each also without a plural ``s`` (so 'mugs' names 'mug')."""
    words = set(re.findall(r"\w+", text.lower()))
    return words | {w[:-1] for w in words if len(w) > 3 and w.endswith("s")}


def _names(phrase: str, words: set[str]) -> bool:
    """Whether every word of ``phrase`` (an object or metadata value) is among ``words``."""
    parts = re.findall(r"\w+", phrase.lower())
    return bool(parts) and all(p in words for p in parts)


def _public_url(url: str) -> str:
    """``url`` without any user:password part, for messages."""
    parts = urllib.parse.urlsplit(url)
    return parts._replace(netloc=parts.netloc.rpartition("@")[2]).geturl()


def _redact(text: str, key: str) -> str:
    return text.replace(key, "***") if key else text
