"""The PvP tasks (section 5.4) on dm_control composer, one concern per module.

- :mod:`~robossl_pvp.tasks.base`: :class:`PvpTask`, the scene, observables and README's task API;
- :mod:`~robossl_pvp.tasks.dish_rack`, :mod:`~robossl_pvp.tasks.table_setting`: the two tasks;
- :mod:`~robossl_pvp.tasks.factories`: ``make_dish_rack``, ``make_table_setting`` (the simulators);
- :mod:`~robossl_pvp.tasks.reference`: the impedance controller's moving reference (servo, actions);
- :mod:`~robossl_pvp.tasks.contact`: the finger pads' contact pairs and their solver settings;
- :mod:`~robossl_pvp.tasks.rendering`: the scene RGB-D camera's render and segmentation masks;
- :mod:`~robossl_pvp.tasks.language`: language targets resolved against object descriptions.
"""

from robossl_pvp.tasks.base import PlacedObject, PvpTask
from robossl_pvp.tasks.contact import PadContact
from robossl_pvp.tasks.dish_rack import DishRack
from robossl_pvp.tasks.factories import make_dish_rack, make_table_setting
from robossl_pvp.tasks.rendering import SceneView
from robossl_pvp.tasks.table_setting import TableSetting

__all__ = [
    "DishRack",
    "PadContact",
    "PlacedObject",
    "PvpTask",
    "SceneView",
    "TableSetting",
    "make_dish_rack",
    "make_table_setting",
]
