"""Composer Entities of the PhotoBot studio: what each thing is and how it looks."""

from robossl_photobot.entities.mannequin import ARCHETYPES, EMOTIONS, PARAMETERS, Mannequin, Stool
from robossl_photobot.entities.objects import CATEGORIES, DISTRACTORS, CatalogueObject
from robossl_photobot.entities.panda import HOME_QPOS, PandaCamera
from robossl_photobot.entities.room import Room, Table
from robossl_photobot.entities.scene import (
    PRESETS,
    SceneSpec,
    SceneVariation,
    sample_scene,
    sample_variation,
)

__all__ = [
    "ARCHETYPES",
    "CATEGORIES",
    "DISTRACTORS",
    "EMOTIONS",
    "HOME_QPOS",
    "PARAMETERS",
    "PRESETS",
    "CatalogueObject",
    "Mannequin",
    "PandaCamera",
    "Room",
    "SceneSpec",
    "SceneVariation",
    "Stool",
    "Table",
    "sample_scene",
    "sample_variation",
]
