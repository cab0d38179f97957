"""Language targets ("blue plate", "plates", "objects") resolved against object descriptions.

The same rule serves the task (this episode's objects, by their names) and the sensing grasp
planner (the objects the camera sees): a target names one object by colour and kind, a kind,
a colour, or every object.
"""

from __future__ import annotations

from collections.abc import Sequence

from robossl.errors import ConfigError

__all__ = ["check_target", "resolve_target"]


def _words(target: str) -> tuple[str, str]:
    words = target.strip().lower()
    return words, words[:-1] if words.endswith("s") else words


def resolve_target(target: str, objects: Sequence) -> list[str]:
    """Names of the objects (each with ``name``, ``kind``, ``colour``) ``target`` means.

    Raises:
        ConfigError: nothing among ``objects`` answers to ``target``; the message lists the
            object names, kinds and colours there are.
    """
    words, singular = _words(target)
    names = [o.name for o in objects]
    if words in names:
        return [words]
    if singular == "object":
        return names
    found = [o.name for o in objects if singular in (o.kind, o.colour)]
    if found:
        return found
    kinds = sorted({o.kind for o in objects})
    colours = sorted({o.colour for o in objects})
    raise ConfigError(
        f"no object in the scene answers to {target!r}: objects {names}, kinds {kinds}, "
        f"colours {colours} (or 'objects')"
    )


def check_target(target: str, kinds: Sequence[str], colours: Sequence[str]) -> None:
    """Refuse a target that no object of these kinds and drawable colours can answer to.

    Raises:
        ConfigError: the target names no kind or drawable colour of the targets.
    """
    _, singular = _words(target)
    kinds = sorted(set(kinds))
    colour, _, kind = singular.rpartition(" ")
    if singular == "object" or singular in kinds or singular in colours:
        return
    if colour in colours and kind in kinds:
        return
    raise ConfigError(
        f"no object of this task can answer to {target!r}: target kinds {kinds}, colours "
        f"{list(colours)}, '<colour> <kind>' or 'objects'"
    )
