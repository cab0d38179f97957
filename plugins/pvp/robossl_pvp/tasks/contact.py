"""The finger pads' contacts with the objects: explicit ``<pair>``s and their solver settings.

The pads meet the objects only through these pairs, so what the pads feel (friction, creep,
preload) can be set apart from every other contact of the scene (plate on rack, plate on
table). :func:`add_pad_pairs` declares them while the model is built; :func:`set_pad_contacts`
fills in their parameters after every compile, since the objects' friction varies per episode.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["PadContact", "add_pad_pairs", "set_pad_contacts"]


@dataclasses.dataclass(frozen=True)
class PadContact:
    """Solver parameters of the finger-pad/object contacts alone (explicit ``<pair>``s).

    The sliding friction of each pair is the object's own coefficient, copied after every
    compile (the objects' friction varies per episode); these set what the pair adds to it.
    With ``torsional`` 0.005 (the objects' own) and MuJoCo's defaults for the rest, the
    pairs reproduce the dynamic contacts exactly (same creep and test values, measured).
    ``torsional`` is 0.05 instead: under the pyramidal cone a held plate turned in the hand
    at 2.3-3.8 deg/s about the pads' axis (a retrieval turned it 9-15 deg, ending episodes
    misplaced); at 0.05 it turns 0.1-1.4 deg/s on the same seeds, while a shallow grasp
    still slips out, a stiff grasp still preloads the plate and the tactile areas are
    unchanged (plugins/pvp/docs/results.md). It stands for the larger, softer patch of the
    dissertation's gel pads; the box pads here are 16 x 8 mm. Damping of the friction rows
    (``solreffriction``) does nothing under the pyramidal cone, and stiffer ``solimp`` or
    ``solref`` help the turn less (measured). A held plate still slides ~5 mm along the pads over a
    retrieval; a stiffer ``solimp`` (0.95/0.99 or 0.99/0.999) cuts that to 2-3 mm but also
    removes the stiff-grasp preload of section 5.4.1 (0.5 mm instead of 6.7), so it is not
    used (measured, plugins/pvp/docs/results.md).

    Attributes:
        condim: contact dimensionality (3: no torsion, 4: torsional, 6: also rolling).
        torsional: torsional friction coefficient (m).
        rolling: rolling friction coefficient (m), used with ``condim`` 6.
        solref: time constant and damping ratio of the contact (all its rows).
        solreffriction: the same for the friction rows only; ``(0, 0)``: as ``solref``.
        solimp: impedance ``(dmin, dmax, width, midpoint, power)``.
    """

    condim: int = 4
    torsional: float = 0.05
    rolling: float = 0.0001
    solref: tuple[float, float] = (0.02, 1.0)
    solreffriction: tuple[float, float] = (0.0, 0.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)


def add_pad_pairs(mjcf_model, pads, geoms) -> None:
    """Declare a contact pair between every pad and every geom of an object."""
    for geom in geoms:
        for pad in pads:
            mjcf_model.contact.add("pair", geom1=pad, geom2=geom)


def set_pad_contacts(physics, contact: PadContact) -> None:
    """Give every pad/object pair the object's sliding friction and ``contact``'s settings."""
    model = physics.model
    sliding = model.geom_friction[model.pair_geom2, 0]
    model.pair_friction[:] = np.column_stack(
        [sliding, sliding, np.full_like(sliding, contact.torsional)]
        + [np.full_like(sliding, contact.rolling)] * 2
    )
    model.pair_dim[:] = contact.condim
    model.pair_solref[:] = contact.solref
    model.pair_solreffriction[:] = contact.solreffriction
    model.pair_solimp[:] = contact.solimp
