"""Composer Entities of the PvP scenes: what each thing is and what can be sensed on it."""

from robossl_pvp.entities.objects import COLOURS, Bowl, Coaster, Cup, Plate, PvpObject
from robossl_pvp.entities.panda import OBJECT_CONTYPE, Panda
from robossl_pvp.entities.scene import DishRack, SceneCamera, Table, Workspace

__all__ = [
    "COLOURS",
    "OBJECT_CONTYPE",
    "Bowl",
    "Coaster",
    "Cup",
    "DishRack",
    "Panda",
    "Plate",
    "PvpObject",
    "SceneCamera",
    "Table",
    "Workspace",
]
