"""Captions of gallery photos and of the user's scene (dissertation section 6.3.2).

The paper concatenates a VLM description, a detector's object list, the photo's metadata
and a people count into one caption, which a sentence transformer embeds. Captioning is a
protocol so a user with a VLM or detector plugs one in; the offline default writes the same
caption from what a detector and the metadata would give (a gallery sidecar's
``caption_inputs``). The user's prompt is worded the same way (:func:`scene_text`), so the
embedding compares like with like.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Captioner", "DetectorCaptioner", "normalise_name", "scene_text"]

#: caption_inputs keys the caption spells out itself; every other key is metadata.
_STRUCTURED = ("description", "objects", "people")


@runtime_checkable
class Captioner(Protocol):
    """Turns one photo into the text the retrieval embeds.

    ``image`` is RGB ``(H, W, 3)`` uint8; ``info`` is the sidecar's ``caption_inputs``
    (``objects``, ``people``, metadata such as ``emotion``; possibly empty).
    """

    def caption(self, image: np.ndarray, info: Mapping[str, Any]) -> str: ...


class DetectorCaptioner:
    """The offline captioner: the paper's caption from detector-like inputs, no model.

    The image is not looked at: without a VLM or detector, the sidecar's object list, people
    count and metadata are what such models would have produced. A ``description`` key
    (a VLM's sentence, when the gallery has one) leads the caption as in the paper.
    """

    def caption(self, image: np.ndarray, info: Mapping[str, Any]) -> str:
        objects = [normalise_name(o) for o in info.get("objects", ()) if str(o).strip()]
        people = info.get("people")
        metadata = {
            str(k): v
            for k, v in info.items()
            if k not in _STRUCTURED and isinstance(v, str | int | float) and str(v).strip()
        }
        parts = []
        if str(info.get("description", "")).strip():
            parts.append(str(info["description"]).strip().rstrip(".") + ".")
        parts.append(_summary(objects, people, metadata.get("emotion")))
        parts.append(f"Objects: {', '.join(objects) if objects else 'none'}.")
        if people is not None:
            parts.append(f"People count: {int(people)}.")
        parts.extend(
            f"{key.replace('_', ' ').capitalize()}: {value}." for key, value in metadata.items()
        )
        return " ".join(parts)


def scene_text(query: str, objects: Sequence[str], people: int | None) -> str:
    """The user prompt the paper embeds: the query, the objects in view, the people count."""
    parts = [query.strip().rstrip(".") + "." if query.strip() else ""]
    if objects:
        parts.append(f"Objects: {', '.join(normalise_name(o) for o in objects)}.")
    if people is not None:
        parts.append(f"People count: {int(people)}.")
    return " ".join(p for p in parts if p)


def normalise_name(name: Any) -> str:
    """An object class as words: ``"Coffee_Mug"`` -> ``"coffee mug"`` (detector names vary)."""
    return " ".join(str(name).replace("_", " ").replace("-", " ").lower().split())


def _summary(objects: list[str], people: Any, emotion: Any) -> str:
    """One plain sentence, the kind a VLM would write, so queries in prose embed nearby."""
    who = "a scene"
    if people is not None:
        count = int(people)
        who = {0: "a scene with no people", 1: "one person"}.get(count, f"{count} people")
    if emotion and people:
        who += f" looking {emotion}"
    elif emotion:
        who += f" with a {emotion} mood"
    things = f" with {_listing(objects)}" if objects else ""
    return f"A photo of {who}{things}."


def _listing(objects: list[str]) -> str:
    named = [f"a {o}" for o in objects]
    return named[0] if len(named) == 1 else ", ".join(named[:-1]) + " and " + named[-1]
