"""``photobot.suggestion``: recall@m* of reference suggestion on held-out scenes (6.3.2).

The paper judged suggestions by a user study; with a generated gallery the labels are free,
so the test is built to be able to fail:

- **Whole scenes are held out.** A query is made from a photo of one scene, and every photo
  of that scene (its sibling views, ``ground_truth.scene_id``) is out of the index, so no
  near copy of the query's own photo can answer it. A gallery without scene ids holds out
  single photos, and the table says so.
- **Queries paraphrase.** With ``query_wording: paraphrase`` the request names the mood in
  other words ("cheerful", "like I own the room") and the scene's objects come in another
  vocabulary ("coffee cup" for a mug), as a user and a detector other than the captioner's
  would; ``labels`` repeats the label words (the easy test).
- **Right** is judged on the labels: a suggestion has the held-out photo's emotion and every
  object of the query's scene.

recall@m* (with its exact binomial 95 % interval) is the share of queries with a right
suggestion among the m* returned: the embedding alone (top m* by cosine), + the offline
re-ranker (top m re-ranked), + the chat re-ranker when ``base_url`` is set, and the chance
level of m* random photos (exact, hypergeometric). The chat row counts only the queries the
endpoint answered; the queries it did not answer, ranked by the offline fallback, are their
own row, labelled as the fallback (metric key ``chat_fallback_rerank``). recall@m of the
embedding is the ceiling any re-ranker of those m can reach.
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
from robossl.stats import binomial_interval
from robossl.validation import PositiveFloat, PositiveInt
from robossl_photobot.captions import normalise_name
from robossl_photobot.gallery import Gallery, generate_gallery
from robossl_photobot.rerank import ChatReranker, OfflineReranker, Query, Reranker
from robossl_photobot.retrieval import ReferenceIndex

__all__ = [
    "LabelledQuery",
    "SuggestionRecall",
    "labelled_queries",
    "paraphrase",
    "recall_table",
]

#: how a user might ask for a mood; one is drawn per query
TEMPLATES = (
    "a {} photo",
    "I want to look {} in this picture",
    "take a photo of me looking {}",
    "a picture where I seem {}",
)

#: the mood in other words (synonyms and descriptions), never the label word itself
EMOTION_WORDS = {
    "happy": ("cheerful", "full of joy", "beaming with a big grin", "delighted"),
    "confident": ("self-assured", "like I own the room", "bold and in charge", "poised"),
    "surprised": ("astonished", "caught off guard", "amazed, jaw dropped", "startled"),
}
#: a detector's vocabulary beside the captioner's catalogue names
OBJECT_WORDS = {
    "mug": "coffee cup",
    "book": "hardcover novel",
    "plate": "dinner dish",
    "fork": "table fork",
    "knife": "butter knife",
    "spoon": "teaspoon",
    "plant": "potted fern",
    "cellphone": "smartphone",
    "bottle": "water flask",
    "ball": "sports ball",
    "box": "cardboard carton",
    "vase": "flower pot",
}


@dataclass(frozen=True)
class LabelledQuery:
    """A held-out photo's labels as a query: the request, the scene, and what is right.

    ``held_out`` is the photo the query was made from, ``scene`` the gallery indices held
    out with it (its scene's photos), ``objects`` the scene's objects as labels (what
    "right" is judged on) whatever words the query uses for them.
    """

    held_out: int
    emotion: str
    query: Query
    scene: frozenset[int] = frozenset()
    objects: tuple[str, ...] = ()


def paraphrase(emotion: str, objects: Sequence[str], gen: np.random.Generator):
    """``(mood words, object words)``: the emotion and objects in other words (see
    :data:`EMOTION_WORDS`, :data:`OBJECT_WORDS`; unknown names are kept)."""
    options = EMOTION_WORDS.get(emotion, (emotion,))
    mood = options[gen.integers(len(options))]
    return mood, tuple(OBJECT_WORDS.get(o, o) for o in objects)


def labelled_queries(
    infos: Sequence[Mapping[str, Any]],
    num_queries: int,
    query_objects: int,
    gen: np.random.Generator,
    scene_ids: Sequence[Any] | None = None,
    wording: Literal["labels", "paraphrase"] = "labels",
) -> list[LabelledQuery]:
    """Up to ``num_queries`` queries from photos with an emotion, people and objects.

    ``scene_ids[i]`` names photo ``i``'s scene (None: each photo its own), whose photos are
    all held out with it; at most one query per scene, so queries are independent.
    """
    ids = list(range(len(infos))) if scene_ids is None else list(scene_ids)
    usable = [
        i
        for i, info in enumerate(infos)
        if info.get("emotion") and info.get("people") and info.get("objects")
    ]
    chosen, seen = [], set()
    for i in gen.permutation(usable).tolist():
        if ids[i] not in seen and len(chosen) < num_queries:
            chosen.append(i)
            seen.add(ids[i])
    queries = []
    for i in sorted(chosen):
        info = infos[i]
        objects = sorted({normalise_name(o) for o in info["objects"]})
        scene = sorted(gen.permutation(objects)[: min(query_objects, len(objects))].tolist())
        mood, words = str(info["emotion"]), tuple(scene)
        if wording == "paraphrase":
            mood, words = paraphrase(mood, scene, gen)
        text = TEMPLATES[gen.integers(len(TEMPLATES))].format(mood)
        siblings = frozenset(j for j, sid in enumerate(ids) if sid == ids[i])
        queries.append(
            LabelledQuery(
                i,
                str(info["emotion"]),
                Query(text, words, int(info["people"])),
                siblings,
                tuple(scene),
            )
        )
    return queries


def _held_out(q: LabelledQuery) -> frozenset[int]:
    return q.scene or frozenset({q.held_out})


def is_right(info: Mapping[str, Any], q: LabelledQuery) -> tuple[bool, bool]:
    """(right emotion, all the query's objects present) of one suggested photo."""
    have = {normalise_name(o) for o in info.get("objects", ())}
    wanted = set(q.objects or q.query.objects)
    return info.get("emotion") == q.emotion, wanted <= have


def recall_table(
    index: ReferenceIndex,
    queries: Sequence[LabelledQuery],
    rerankers: Mapping[str, Reranker],
    m: int,
    m_star: int,
) -> tuple[list[dict[str, Any]], list[LabelledQuery]]:
    """One row per method (recall, emotion and object hit rates at m*); unanswerable queries.

    A query is unanswerable when no photo outside its held-out scene is right for it; it is
    left out of every row (recall is undefined there) and returned. A re-ranker that fell
    back (its ranking names another re-ranker) counts in a row of its own,
    ``embedding + <name> re-rank, fallback: <who ranked>``, not in its own row.
    """
    answerable, relevant, pools = [], [], []
    for q in queries:
        out = _held_out(q)
        count = sum(all(is_right(info, q)) for i, info in enumerate(index.infos) if i not in out)
        if count:
            answerable.append(q)
            relevant.append(count)
            pools.append(len(index.names) - len(out))
    hits: dict[str, list[tuple[bool, bool, bool]]] = {"embedding": [], f"embedding@{m}": []}
    hits.update({f"embedding + {name} re-rank": [] for name in rerankers})
    for q in answerable:
        out = _held_out(q)
        found = [c for c in index.candidates(q.query, m + len(out)) if c.index not in out][:m]
        hits["embedding"].append(_hit([c.info for c in found[:m_star]], q))
        hits[f"embedding@{m}"].append(_hit([c.info for c in found], q))
        for name, reranker in rerankers.items():
            ranking = reranker.rerank(q.query, found, m_star)
            method = f"embedding + {name} re-rank"
            if ranking.reranker != getattr(reranker, "name", ranking.reranker):
                method += f", fallback: {ranking.reranker}"
            hits.setdefault(method, []).append(_hit([p.candidate.info for p in ranking.picks], q))
    chance = [
        1 - math.comb(pool - r, m_star) / math.comb(pool, m_star)
        for r, pool in zip(relevant, pools, strict=True)
    ]
    rows = [
        _row(method, m if method.endswith(f"@{m}") else m_star, h)
        for method, h in hits.items()
        if h or method in ("embedding", f"embedding@{m}")
    ]
    rows.append(
        {
            "method": "chance (random photos)",
            "k": m_star,
            "recall": _mean(chance),
            "recall_low": math.nan,
            "recall_high": math.nan,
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
    low, high = binomial_interval(int(columns[:, 0].sum()), len(hits))
    return {
        "method": method,
        "k": k,
        "recall": recall,
        "recall_low": low,
        "recall_high": high,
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
    """Recall@m* of reference suggestion on queries from held-out scenes (section 6.3.2).

    Args:
        gallery: the gallery folder (images and their JSON sidecars); None generates one of
            ``num_images`` studio photos of ``image_size`` px into the run's cache (built
            once per size, run seed and simulator, shared by later runs), its studios made
            by the run's simulator when it has one.
        num_images, image_size: the generated gallery's size (the paper's: 75 images).
        num_queries: held-out scenes queried, one photo each (fewer when fewer are labelled).
        query_objects: how many of a held-out photo's objects the query's scene shows.
        query_wording: ``paraphrase`` (other words for the mood and the objects) or
            ``labels`` (the label words themselves).
        m, m_star: the coarse top m by cosine and the suggestions kept (paper: 16, 3).
        base_url: an OpenAI-compatible endpoint; adds a chat re-rank row when set.
        chat_model, api_key_env, timeout_s: the chat re-ranker's model, the NAME of the
            environment variable holding its key (None: no key), and its deadline.
        max_timeouts: consecutive endpoint timeouts after which it is not asked again.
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
        query_wording: Literal["labels", "paraphrase"] = "paraphrase",
        m: PositiveInt = 16,
        m_star: PositiveInt = 3,
        base_url: str | None = None,
        chat_model: str = "gpt-4",
        api_key_env: str | None = "OPENAI_API_KEY",
        timeout_s: PositiveFloat = 20.0,
        max_timeouts: PositiveInt = 3,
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
        self.query_wording = query_wording
        self.m, self.m_star, self.backend = m, m_star, backend
        self.rerankers: dict[str, Reranker] = {"offline": OfflineReranker()}
        if base_url:
            self.rerankers["chat"] = ChatReranker(
                base_url, chat_model, api_key_env, timeout_s, max_timeouts=max_timeouts
            )

    def __call__(self, ctx: EvalContext) -> dict[str, float]:
        gallery = Gallery(self.folder(ctx.simulator))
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
        scene_ids = [(image.ground_truth or {}).get("scene_id") for image in gallery]
        by_scene = all(sid is not None for sid in scene_ids)
        queries = labelled_queries(
            infos,
            self.num_queries,
            self.query_objects,
            rng(ctx),
            scene_ids if by_scene else None,
            self.query_wording,
        )
        if not queries:
            raise ConfigError(
                f"The gallery {gallery.folder} has no photo with an emotion, people and objects "
                "in its caption inputs, so no labelled query can be made from it."
            )
        rows, unanswerable = recall_table(index, queries, self.rerankers, self.m, self.m_star)
        held = "whole scenes held out" if by_scene else "single photos held out (no scene ids)"
        title = (
            f"Reference suggestion, recall@{self.m_star} (exact 95 % interval) on "
            f"{rows[0]['queries']} queries of a {len(names)}-photo gallery, {held}, "
            f"{self.query_wording} wording ({len(unanswerable)} with no right photo left out); "
            "right = same emotion and every queried object present"
        )
        write_table(rows, ctx.output_dir, "suggestion", title=title)
        save_figure(ctx, recall_figure(rows), "suggestion")
        metrics = {f"recall_at_{r['k']}/{_key(r['method'])}": r["recall"] for r in rows}
        metrics.update(queries=float(rows[0]["queries"]), unanswerable=float(len(unanswerable)))
        return metrics

    def folder(self, studio=None) -> Path:
        """The configured gallery, or the generated one in the cache (built on first use),
        its scenes made by ``studio`` (the run's simulator spec; None: ``make_studio``)."""
        if self.gallery is not None:
            return Path(self.gallery)
        if self.cache_dir is None:
            raise ConfigError(
                "photobot.suggestion has no `gallery` folder and no cache to generate one in; "
                "set `gallery=<folder>` or run through robossl (paths.cache_dir)."
            )
        config = {"num_images": self.num_images, "image_size": self.image_size, "seed": self.seed}
        if studio is not None:
            config["studio"] = studio.cache_key()

        def build(folder: Path) -> None:
            generate_gallery(
                folder, self.num_images, self.image_size, seed=self.seed, studio=studio
            )

        return get_or_build(self.cache_dir, "photobot-gallery", config, _GALLERY_VERSION, build)


#: bump when generate_gallery's output changes, so cached galleries are rebuilt
_GALLERY_VERSION = "2"  # 2: ground_truth.scene_id


def _key(method: str) -> str:
    """A metric name for a method: ``embedding + offline re-rank`` -> ``offline_rerank``,
    ``embedding + chat re-rank, fallback: offline`` -> ``chat_fallback_rerank``."""
    if method.startswith("chance"):
        return "chance"
    if method.startswith("embedding + "):
        name, _, fallback = method.removeprefix("embedding + ").partition(", fallback: ")
        name = name.replace(" re-rank", "")
        return f"{name}_fallback_rerank" if fallback else f"{name}_rerank"
    return "embedding"
