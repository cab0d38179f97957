"""What every studio entity shares: how its geoms take part in the arm's collision checks.

The studio never simulates contact dynamics (the camera arm moves kinematically and the
scene is static), but IK solutions must not put the arm or the camera inside the table, an
object or the mannequin. So only arm-versus-scene pairs generate contacts: scene geoms have
``contype 0, conaffinity SCENE_BIT``, the arm's collision geoms ``contype SCENE_BIT,
conaffinity 0``; MuJoCo makes a contact when ``contype_a & conaffinity_b`` is non-zero, so
scene-scene and arm-arm pairs never do, and any contact at all is a collision of the arm.
"""

from __future__ import annotations

from dm_control import composer

__all__ = ["SCENE_BIT", "StaticEntity", "add_scene_geom"]

SCENE_BIT = 2


def add_scene_geom(body, **attributes):
    """Add a geom that the arm collides with and nothing else does."""
    return body.add("geom", contype=0, conaffinity=SCENE_BIT, **attributes)


class StaticEntity(composer.Entity):
    """An entity without joints whose geoms form one segmentation class.

    Subclasses build ``self._mjcf_root`` and set ``category`` (the class name the
    segmentation and captions use).
    """

    category = "thing"

    @property
    def mjcf_model(self):
        """The entity's MJCF model."""
        return self._mjcf_root

    @property
    def geoms(self) -> list:
        """All of the entity's geoms (they share its segmentation id)."""
        return list(self._mjcf_root.find_all("geom"))
