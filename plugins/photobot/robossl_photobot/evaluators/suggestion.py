"""``photobot.suggestion``: recall@m* of reference suggestion on labelled queries (6.3.2).

The paper judged suggestions by a user study; with a generated gallery the labels are free.
Each query is a gallery photo held out of the index (leave-one-out): its emotion worded as a
request ("I want to look happy") and ``query_objects`` of its objects as the scene in view,
with its people count. A suggestion is right when it has the query's emotion and every one
of the query's objects. recall@m* is the share of queries with a right suggestion among the
m* returned, for the embedding alone (the top m* by cosine), embedding + the offline
re-ranker (top m re-ranked), embedding + the chat re-ranker when ``base_url`` is set, and
the chance level of m* random photos (exact, hypergeometric). recall@m of the embedding is
the ceiling any re-ranker of those m can reach.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from robossl.cache import get_or_build
from robossl.errors import ConfigError
from robossl.evaluation import EvalContext, Needs, rng, save_figure, write_table
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.captions import normalise_name
from robossl_photobot.gallery import Gallery, generate_gallery
from robossl_photobot.rerank import ChatReranker, OfflineReranker, Query, Reranker
from robossl_photobot.retrieval import ReferenceIndex

__all__ = ["LabelledQuery", "SuggestionRecall", "labelled_queries", "recall_table"]

#: how a user might ask for a mood; one is drawn per query
TEMPLATES = (
    "a {} photo",
    "I want to look {} in this picture",
    "take a photo of me looking {}",
    "a picture where I seem {}",
)


@dataclass(frozen=True)
class LabelledQuery:
    """A held-out photo's labels as a query: the request, the scene, and what is right."""

    held_out: int
    emotion: str
    query: Query


def labelled_queries(
    infos: Sequence[Mapping[str, Any]],
    num_queries: int,
    query_objects: int,
    gen: np.random.Generator,
) -> list[LabelledQuery]:
    """Up to ``num_queries`` queries from photos with an emotion, people and objects."""
    usable = [
        i
        for i, info in enumerate(infos)
        if info.get("emotion") and info.get("people") and info.get("objects")
    ]
    chosen = sorted(gen.permutation(usable)[:num_queries].tolist())
    queries = []
    for i in chosen:
        info = infos[i]
        objects = sorted({normalise_name(o) for o in info["objects"]})
        scene = sorted(gen.permutation(objects)[: min(query_objects, len(objects))].tolist())
        text = TEMPLATES[gen.integers(len(TEMPLATES))].format(info["emotion"])
        queries.append(
            LabelledQuery(i, str(info["emotion"]), Query(text, tuple(scene), int(info["people"])))
        )
    return queries


def is_right(info: Mapping[str, Any], q: LabelledQuery) -> tuple[bool, bool]:
    """(right emotion, all the query's objects present) of one suggested photo."""
    have = {normalise_name(o) for o in info.get("objects", ())}
    return info.get("emotion") == q.emotion, set(q.query.objects) <= have


def recall_table(
    index: ReferenceIndex,
    queries: Sequence[LabelledQuery],
    rerankers: Mapping[str, Reranker],
    m: int,
    m_star: int,
) -> tuple[list[dict[str, Any]], list[LabelledQuery]]:
    """One row per method (recall, emotion and object hit rates at m*); unanswerable queries.

    A query is unanswerable when no other photo of the gallery is right for it; it is left
    out of every row (recall is undefined there) and returned.
    """
    answerable, relevant = [], []
    for q in queries:
        count = sum(all(is_right(info, q)) for i, info in enumerate(index.infos) if i != q.held_out)
        if count:
            answerable.append(q)
            relevant.append(count)
    hits: dict[str, list[tuple[bool, bool, bool]]] = {"embedding": [], f"embedding@{m}": []}
    hits.update({f"embedding + {name} re-rank": [] for name in rerankers})
    for q in answerable:
        found = [c for c in index.candidates(q.query, m + 1) if c.index != q.held_out][:m]
        hits["embedding"].append(_hit([c.info for c in found[:m_star]], q))
        hits[f"embedding@{m}"].append(_hit([c.info for c in found], q))
        for name, reranker in rerankers.items():
            picks = reranker.rerank(q.query, found, m_star).picks
            hits[f"embedding + {name} re-rank"].append(_hit([p.candidate.info for p in picks], q))
    pool = len(index.names) - 1
    chance = [1 - math.comb(pool - r, m_star) / math.comb(pool, m_star) for r in relevant]
    rows = [
        _row(method, m if method.endswith(f"@{m}") else m_star, h) for method, h in hits.items()
    ]
    rows.append(
        {
            "method": "chance (random photos)",
            "k": m_star,
            "recall": _mean(chance),
            "right_emotion": math.nan,
            "objects_present": math.nan,
            "queries": len(answerable),
        }
    )
    return rows, [q for q in queries if q not in answerable]


def _hit(infos: Sequence[Mapping[str, Any]], q: LabelledQuery) -> tuple[bool, bool, bool]:
    marks = [is_right(info, q) for info in infos]
    return any(e and o for e, o in marks), any(e for e, _ in marks), any(o for _, o in marks)


def _row(method: str, k: int, hits: list[tuple[bool, bool, bool]]) -> dict[str, Any]:
    columns = np.asarray(hits, dtype=float).reshape(-1, 3)
    recall, emotion, objects = (_mean(columns[:, j]) for j in range(3))
    return {
        "method": method,
        "k": k,
        "recall": recall,
        "right_emotion": emotion,
        "objects_present": objects,
        "queries": len(hits),
    }


def recall_figure(rows: list[dict[str, Any]]):
    """Recall per method with its binomial 95 % interval; chance as a dashed line."""
    from robossl import figures

    fig, axes = figures.new_figure(1, 1, panel=(5.2, 3.2))
    ax = axes[0, 0]
    methods = [r for r in rows if not r["method"].startswith("chance")]
    chance = [r for r in rows if r["method"].startswith("chance")]
    n = max(1, int(rows[0]["queries"]))
    half = [1.96 * math.sqrt(max(r["recall"] * (1 - r["recall"]), 0.0) / n) for r in methods]
    labels = [f"{r['method']}\n(top {r['k']})" for r in methods]
    ax.bar(
        labels,
        [r["recall"] for r in methods],
        yerr=half,
        capsize=3,
        color=figures.colors(len(methods)),
    )
    if chance and math.isfinite(chance[0]["recall"]):
        ax.axhline(chance[0]["recall"], color="k", ls="--", lw=0.8, label="chance (random photos)")
        ax.legend(fontsize=7.5, frameon=False)
    ax.set(xlabel="method", ylabel=f"recall over {n} queries", ylim=(0, 1.05))
    ax.tick_params(axis="x", labelsize=7)
    return fig


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


class SuggestionRecall:
    """Recall@m* of reference suggestion on leave-one-out labelled queries (section 6.3.2).

    Args:
        gallery: the gallery folder (images and their JSON sidecars); None generates one of
            ``num_images`` studio photos of ``image_size`` px into the run's cache (built
            once per size and run seed, shared by later runs).
        num_images, image_size: the generated gallery's size (the paper's: 75 images).
        num_queries: held-out photos used as queries (fewer when fewer are labelled).
        query_objects: how many of a held-out photo's objects the query's scene shows.
        m, m_star: the coarse top m by cosine and the suggestions kept (paper: 16, 3).
        base_url: an OpenAI-compatible endpoint; adds a chat re-rank row when set.
        chat_model, api_key_env, timeout_s: the chat re-ranker's model, the NAME of the
            environment variable holding its key (None: no key), and its deadline.
        backend: the vector index, ``numpy`` or ``faiss`` (needs faiss-cpu).
    """

    needs = Needs()
    caption = (
        "Recall of reference suggestion on leave-one-out queries of a generated gallery: "
        "embedding alone, with re-ranking, and random photos (chance)."
    )
    headline = {
        "recall_at_*/embedding": "right photo among the suggestions, embedding alone",
        "recall_at_*/offline_rerank": "the same after the offline re-ranker",
        "recall_at_*/chance": "baseline: random photos",
    }

    def __init__(
        self,
        gallery: str | None = None,
        num_images: PositiveInt = 75,
        image_size: PositiveInt = 96,
        num_queries: PositiveInt = 30,
        query_objects: PositiveInt = 2,
        m: PositiveInt = 16,
        m_star: PositiveInt = 3,
        base_url: str | None = None,
        chat_model: str = "gpt-4",
        api_key_env: str | None = "OPENAI_API_KEY",
        timeout_s: PositiveFloat = 20.0,
        backend: Literal["numpy", "faiss"] = "numpy",
        cache_dir: str | None = None,
        seed: int = 0,
    ):
        if m_star > m:
            raise ConfigError(f"m_star={m_star} suggestions cannot come from m={m} candidates.")
        if gallery is None and num_images <= m_star:
            raise ConfigError(
                f"`num_images={num_images}`: each leave-one-out query ranks the other "
                f"{num_images - 1} photos, fewer than the m_star={m_star} suggestions it keeps. "
                f"Generate at least {m_star + 1} photos (`num_images={m_star + 1}`), or lower "
                f"`m_star`."
            )
        self.gallery, self.num_images, self.image_size = gallery, num_images, image_size
        self.cache_dir, self.seed = cache_dir, seed
        self.num_queries, self.query_objects = num_queries, query_objects
        self.m, self.m_star, self.backend = m, m_star, backend
        self.rerankers: dict[str, Reranker] = {"offline": OfflineReranker()}
        if base_url:
            self.rerankers["chat"] = ChatReranker(base_url, chat_model, api_key_env, timeout_s)

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        gallery = Gallery(self.folder())
        names = [image.name for image in gallery]
        infos = [image.caption_inputs for image in gallery]
        images = [image.rgb() for image in gallery]
        if len(names) <= self.m_star:
            raise ConfigError(
                f"The gallery {gallery.folder} has {len(names)} photos; each leave-one-out query "
                f"needs m_star={self.m_star} others to suggest. Use a larger gallery or a "
                f"smaller `m_star`."
            )
        index = ReferenceIndex.from_caption_inputs(names, infos, images, backend=self.backend)
        queries = labelled_queries(infos, self.num_queries, self.query_objects, rng(ctx))
        if not queries:
            raise ConfigError(
                f"The gallery {gallery.folder} has no photo with an emotion, people and objects "
                "in its caption inputs, so no labelled query can be made from it."
            )
        rows, unanswerable = recall_table(index, queries, self.rerankers, self.m, self.m_star)
        title = (
            f"Reference suggestion, recall@{self.m_star} on {rows[0]['queries']} leave-one-out "
            f"queries of a {len(names)}-photo gallery ({len(unanswerable)} with no right photo "
            "left out); right = same emotion and every queried object present"
        )
        write_table(rows, ctx.output_dir, "suggestion", title=title)
        save_figure(ctx, recall_figure(rows), "suggestion")
        metrics = {f"recall_at_{r['k']}/{_key(r['method'])}": r["recall"] for r in rows}
        metrics.update(queries=float(rows[0]["queries"]), unanswerable=float(len(unanswerable)))
        return metrics

    def folder(self) -> Path:
        """The configured gallery, or the generated one in the cache (built on first use)."""
        if self.gallery is not None:
            return Path(self.gallery)
        if self.cache_dir is None:
            raise ConfigError(
                "photobot.suggestion has no `gallery` folder and no cache to generate one in; "
                "set `gallery=<folder>` or run through robossl (paths.cache_dir)."
            )
        config = {"num_images": self.num_images, "image_size": self.image_size, "seed": self.seed}

        def build(folder: Path) -> None:
            generate_gallery(folder, self.num_images, self.image_size, seed=self.seed)

        return get_or_build(self.cache_dir, "photobot-gallery", config, _GALLERY_VERSION, build)


#: bump when generate_gallery's output changes, so cached galleries are rebuilt
_GALLERY_VERSION = "1"


def _key(method: str) -> str:
    """A metric name for a method: ``embedding + offline re-rank`` -> ``offline_rerank``."""
    if method.startswith("chance"):
        return "chance"
    if method.startswith("embedding + "):
        return method.removeprefix("embedding + ").replace(" re-rank", "_rerank")
    return "embedding"
