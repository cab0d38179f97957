"""Dish-rack loading (Fig 5.6a): plates of varied shape, mass and friction in rack slots."""

from __future__ import annotations

import mujoco
import numpy as np

from robossl_pvp.entities import COLOURS, Plate
from robossl_pvp.entities import DishRack as Rack
from robossl_pvp.tasks.base import PvpTask

__all__ = ["DishRack"]


class DishRack(PvpTask):
    """Dish-rack loading: plates of varied radius, mass, friction and colour in rack slots.

    Each episode draws every plate's radius (8-11 cm), thickness (10-14 mm), mass
    (0.2-0.6 kg), friction coefficient (0.5-1.0) and a distinct colour, which names it
    (``"blue plate"``); plates fill the slots in order and settle, leaning on a tine; that
    settled pose is the plate's goal.
    """

    radius_range = (0.08, 0.11)
    thickness_range = (0.010, 0.014)
    mass_range = (0.2, 0.6)
    friction_range = (0.5, 1.0)

    def __init__(
        self,
        num_plates: int = 3,
        num_slots: int | None = None,
        colours: tuple[str, ...] | None = None,
        image_size: int = 128,
        control_timestep: float = 0.2,
    ):
        super().__init__(image_size=image_size, control_timestep=control_timestep)
        self.rack = Rack(num_slots=num_slots or num_plates)
        self.arena.attach(self.rack)
        self._colours = colours
        if colours is not None:
            self.episode_colours = tuple(colours[:num_plates])
        self.plates = [self._add_object(Plate(f"plate {i}", "white")) for i in range(num_plates)]

    def initialize_episode_mjcf(self, random_state) -> None:
        """Draw this episode's plates (their shape changes the model: composer recompiles)."""
        palette = self._colours or tuple(random_state.permutation(sorted(COLOURS)))
        for plate, colour in zip(self.plates, palette, strict=False):
            plate.configure(
                radius=random_state.uniform(*self.radius_range),
                thickness=random_state.uniform(*self.thickness_range),
                mass=random_state.uniform(*self.mass_range),
                friction=random_state.uniform(*self.friction_range),
            )
            plate.set_colour(colour)
            plate.name = f"{colour} plate"

    def _place_objects(self, physics, random_state) -> None:
        for slot, plate in enumerate(self.plates):
            pose = self.rack.slot_pose(slot, plate.radius, plate.thickness)
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, pose[:3, :3].ravel())
            plate.set_pose(physics, position=pose[:3, 3], quaternion=quat)
            plate.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
