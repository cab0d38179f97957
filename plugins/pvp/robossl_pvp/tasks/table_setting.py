"""Table setting (Fig 5.6b): a bowl on a plate and a cup on a coaster."""

from __future__ import annotations

import numpy as np

from robossl_pvp.entities import COLOURS, Bowl, Coaster, Cup, Plate
from robossl_pvp.tasks.base import PvpTask

__all__ = ["TableSetting"]


class TableSetting(PvpTask):
    """Table setting: a bowl on a plate and a cup on a coaster (the bowl and cup are placed).

    Each episode draws the colours (naming the objects) and jitters the supports' positions
    by up to 2 cm; the bowl and cup start centred on their supports, their goals.
    """

    def __init__(self, image_size: int = 128, control_timestep: float = 0.2):
        super().__init__(image_size=image_size, control_timestep=control_timestep)
        self.plate = self._add_object(
            Plate("plate", "white", radius=0.11, thickness=0.01, mass=0.4), target=False
        )
        self.coaster = self._add_object(Coaster("coaster", "black"), target=False)
        self.bowl = self._add_object(Bowl("bowl", "red"))
        self.cup = self._add_object(Cup("cup", "blue"))
        self._centres = {"plate": np.array([0.0, -0.1]), "coaster": np.array([0.02, 0.14])}

    def initialize_episode_mjcf(self, random_state) -> None:
        """Draw the four colours (distinct) and name the objects after them."""
        colours = random_state.permutation(sorted(COLOURS))[:4]
        for obj, colour in zip(
            (self.plate, self.coaster, self.bowl, self.cup), colours, strict=True
        ):
            obj.set_colour(str(colour))
            obj.name = f"{colour} {obj.kind}"

    def _place_objects(self, physics, random_state) -> None:
        stacks = ((self.plate, self.bowl, self.plate.thickness), (self.coaster, self.cup, 0.006))
        for support, item, height in stacks:
            xy = self._centres[support.kind] + random_state.uniform(-0.02, 0.02, 2)
            lift = self.plate.thickness / 2 if support is self.plate else 0.0
            support.set_pose(physics, position=[*xy, lift + 0.0005], quaternion=[1, 0, 0, 0])
            item.set_pose(physics, position=[*xy, height + 0.001], quaternion=[1, 0, 0, 0])
