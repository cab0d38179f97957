"""What a studio scene holds: the preset scenes of Fig 6.7 and random catalogue scenes.

A :class:`SceneSpec` is drawn once from ``random_state`` before the MJCF is built, so the
same seed gives the same scene. Presets (``mug_and_book``, ``plate_and_utensils``, each also
``_distractors``, ``human_and_cellphone``, ``confident_human``) put their objects at a
nominal layout with a few centimetres of jitter: two seeds of a preset are the same kind of
scene with different object instances, colours and a similar layout, the reference/current
pairs of section 6.4.2. Distractors, as there, are extra copies of scene objects plus clutter.
Random scenes draw 1-4 catalogue objects, 0-2 clutter objects and, with probability 0.6, a
posed mannequin, and place them without overlap.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robossl_photobot.entities.mannequin import ARCHETYPES, EMOTIONS, PARAMETERS
from robossl_photobot.entities.objects import CATEGORIES, DISTRACTORS

__all__ = [
    "PRESETS",
    "SceneSpec",
    "SceneVariation",
    "place_objects",
    "sample_scene",
    "sample_variation",
]

# preset -> (objects with nominal (x, y, yaw deg) on the table, a person?, a forced emotion)
_Layout = list[tuple[str, tuple[float, float, float]]]
PRESETS: dict[str, tuple[_Layout, bool, str | None]] = {
    "mug_and_book": ([("mug", (-0.05, 0.14, 0)), ("book", (0.0, -0.12, 10))], False, None),
    "mug_and_book_distractors": (
        [
            ("mug", (-0.05, 0.14, 0)),
            ("book", (0.0, -0.12, 10)),
            ("mug", (0.12, -0.32, 40)),
            ("distractor", (-0.12, 0.33, 0)),
        ],
        False,
        None,
    ),
    "plate_and_utensils": (
        [
            ("plate", (0.0, 0.0, 0)),
            ("fork", (0.0, 0.18, 90)),
            ("knife", (0.0, -0.17, 90)),
            ("spoon", (0.0, -0.24, 90)),
        ],
        False,
        None,
    ),
    "plate_and_utensils_distractors": (
        [
            ("plate", (0.0, 0.0, 0)),
            ("fork", (0.0, 0.18, 90)),
            ("knife", (0.0, -0.17, 90)),
            ("spoon", (0.0, -0.24, 90)),
            ("fork", (-0.14, 0.32, 60)),
            ("distractor", (0.14, -0.36, 0)),
        ],
        False,
        None,
    ),
    "human_and_cellphone": ([("cellphone", (-0.1, 0.12, 20))], True, None),
    "confident_human": ([("plant", (0.05, -0.28, 0))], True, "confident"),
}

_SUBJECTS = tuple(c for c in CATEGORIES if c not in DISTRACTORS)


@dataclass(frozen=True)
class SceneSpec:
    """What to build: objects (categories, nominal placements or None), the person's pose.

    ``emotion`` is ``"none"`` and ``archetype`` None when there is no person;
    ``parameters`` are the continuous pose parameters in degrees.
    """

    name: str
    objects: list[str]
    layout: list[tuple[float, float, float] | None]
    person: bool
    emotion: str = "none"
    archetype: str | None = None
    parameters: dict[str, float] = field(default_factory=dict)


def sample_scene(
    random_state: np.random.RandomState, scene: str | None = None, emotion: str | None = None
) -> SceneSpec:
    """Draw a scene: a preset (``scene``) or a random one (None); ``emotion`` forces the
    person's emotion category (and, in a random scene, that there is a person)."""
    rs = random_state
    if scene is not None:
        layout, person, forced = PRESETS[scene]
        objects = [
            DISTRACTORS[rs.randint(len(DISTRACTORS))] if c == "distractor" else c for c, _ in layout
        ]
        nominal = [
            (
                x + rs.uniform(-0.03, 0.03),
                y + rs.uniform(-0.03, 0.03),
                np.deg2rad(yaw + rs.uniform(-15, 15)),
            )
            for _, (x, y, yaw) in layout
        ]
        emotion = emotion or forced
    else:
        person = emotion is not None or rs.uniform() < 0.6
        count, clutter = rs.randint(1, 5), rs.randint(0, 3)
        objects = [_SUBJECTS[i] for i in rs.randint(len(_SUBJECTS), size=count)]
        objects += [DISTRACTORS[i] for i in rs.randint(len(DISTRACTORS), size=clutter)]
        nominal = [None] * len(objects)
        scene = "random"
    if not person:
        return SceneSpec(scene, objects, nominal, False)
    emotion = emotion or EMOTIONS[rs.randint(len(EMOTIONS))]
    names = sorted(ARCHETYPES[emotion])
    archetype = names[rs.randint(len(names))]
    parameters = {k: float(rs.uniform(lo, hi)) for k, (lo, hi) in PARAMETERS.items()}
    return SceneSpec(scene, objects, nominal, True, emotion, archetype, parameters)


@dataclass(frozen=True)
class SceneVariation:
    """How one seed's room differs from another's, beyond colours and textures.

    Without it every scene shares the room's and table's geometry and lighting, so matches
    on walls and table give away the reference camera's pose across seeds (issue 21). The
    ranges keep the table in the home view and the presets' layouts on the table top.

    Attributes:
        half_extent, height: the room's floor half sizes and wall height, metres.
        light_gain, light_shift: the lights' intensity factor and ``(x, y)`` offset.
        table_half_size, table_top_z: the table top's half sizes and height, metres.
        table_offset: ``(x, y)`` metres the table (and all on it) moves from its nominal spot.
        person_offset: metres the mannequin and stool move along x.
        clutter: extra distractor categories placed at random free spots.
    """

    half_extent: tuple[float, float] = (2.2, 1.8)
    height: float = 2.6
    light_gain: float = 1.0
    light_shift: tuple[float, float] = (0.0, 0.0)
    table_half_size: tuple[float, float] = (0.28, 0.45)
    table_top_z: float = 0.74
    table_offset: tuple[float, float] = (0.0, 0.0)
    person_offset: float = 0.0
    clutter: tuple[str, ...] = ()


def sample_variation(random_state: np.random.RandomState) -> SceneVariation:
    """A room, table, lighting and clutter drawn from ``random_state`` (see
    :class:`SceneVariation`); the fixed room is ``SceneVariation()``."""
    rs = random_state
    clutter = tuple(DISTRACTORS[i] for i in rs.randint(len(DISTRACTORS), size=rs.randint(0, 3)))
    return SceneVariation(
        half_extent=(float(rs.uniform(1.7, 2.8)), float(rs.uniform(1.3, 2.3))),
        height=float(rs.uniform(2.3, 3.1)),
        light_gain=float(rs.uniform(0.6, 1.4)),
        light_shift=(float(rs.uniform(-0.6, 0.6)), float(rs.uniform(-0.8, 0.8))),
        table_half_size=(float(rs.uniform(0.25, 0.34)), float(rs.uniform(0.43, 0.55))),
        table_top_z=float(rs.uniform(0.68, 0.8)),
        table_offset=(float(rs.uniform(-0.06, 0.08)), float(rs.uniform(-0.08, 0.08))),
        person_offset=float(rs.uniform(-0.05, 0.12)),
        clutter=clutter,
    )


def place_objects(
    random_state: np.random.RandomState,
    radii: list[float],
    layout: list[tuple[float, float, float] | None],
    half_size: np.ndarray,
    tries: int = 200,
) -> list[tuple[float, float, float] | None]:
    """``(x, y, yaw)`` in the table's frame per object: its nominal placement, or a random
    one inside the top whose footprint overlaps no other; None when none fits."""
    placed: list[tuple[float, float, float] | None] = []
    for radius, nominal in zip(radii, layout, strict=True):
        if nominal is not None:
            placed.append(nominal)
            continue
        bound = np.maximum(half_size - min(radius, 0.12) - 0.02, 0.0)
        spot = None
        for _ in range(tries):
            x, y = random_state.uniform(-bound, bound)
            clear = all(
                np.hypot(x - p[0], y - p[1]) > radius + r
                for p, r in zip(placed, radii, strict=False)
                if p is not None
            )
            if clear:
                spot = (float(x), float(y), float(random_state.uniform(-np.pi, np.pi)))
                break
        placed.append(spot)
    return placed
