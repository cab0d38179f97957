"""The simulator factories the platform calls (``pvp.dish_rack``, ``pvp.table_setting``)."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from annotated_types import Ge, Le
from dm_control import composer

from robossl.errors import ConfigError
from robossl.validation import PositiveFloat, PositiveInt, validated
from robossl_pvp.entities import COLOURS
from robossl_pvp.tasks.base import BASE, PvpTask
from robossl_pvp.tasks.dish_rack import DishRack
from robossl_pvp.tasks.table_setting import TableSetting

__all__ = ["make_dish_rack", "make_table_setting"]

RandomState = int | np.random.RandomState | None
ImageSize = Annotated[int, Ge(16), Le(1024)]

_REACH = 0.78  # horizontal reach (m) from the base beyond which a slot counts as unreachable


def _environment(task: PvpTask, random_state: RandomState) -> composer.Environment:
    return composer.Environment(
        task,
        random_state=random_state,
        strip_singleton_obs_buffer_dim=True,
        recompile_mjcf_every_episode=True,
    )


@validated
def make_dish_rack(
    num_plates: PositiveInt = 3,
    image_size: ImageSize = 128,
    random_state: RandomState = None,
    num_slots: PositiveInt | None = None,
    colours: tuple[str, ...] | None = None,
    control_timestep: PositiveFloat = 0.2,
) -> composer.Environment:
    """A fresh dish-rack environment (``pvp.dish_rack``).

    Args:
        num_plates: plates in the rack, one per slot from the first.
        image_size: side of the square wrist-camera frame ``wrist_rgb``.
        random_state: seed or RandomState of the episodes' plates.
        num_slots: slots of the rack (default: one per plate).
        colours: the plates' colours in slot order (default: drawn per episode); they name
            the plates (``"blue plate"``).
        control_timestep: seconds per action (0.2: the dissertation's 5 Hz policy).

    Raises:
        ConfigError: more plates than slots or colours, an unknown colour, or a slot
            beyond the arm's reach.
    """
    slots = num_slots or num_plates
    if num_plates > slots:
        raise ConfigError(f"make_dish_rack: num_plates={num_plates} > num_slots={slots}")
    if num_plates > len(COLOURS):
        raise ConfigError(
            f"make_dish_rack: num_plates={num_plates}, but plates are named by colour and "
            f"there are {len(COLOURS)}: {sorted(COLOURS)}"
        )
    if colours is not None:
        _check_colours(colours, num_plates)
    task = DishRack(num_plates, slots, colours, image_size, control_timestep)
    _check_reach(task.rack.slot_y)
    return _environment(task, random_state)


@validated
def make_table_setting(
    image_size: ImageSize = 128,
    random_state: RandomState = None,
    control_timestep: PositiveFloat = 0.2,
) -> composer.Environment:
    """A fresh table-setting environment (``pvp.table_setting``): bowl on plate, cup on coaster."""
    return _environment(TableSetting(image_size, control_timestep), random_state)


def _check_colours(colours: tuple[str, ...], num_plates: int) -> None:
    unknown = [c for c in colours if c not in COLOURS]
    if unknown:
        raise ConfigError(f"make_dish_rack.colours: unknown {unknown}; valid: {sorted(COLOURS)}")
    if len(colours) != num_plates or len(set(colours)) != len(colours):
        raise ConfigError(
            f"make_dish_rack.colours: need {num_plates} distinct colours (they name the "
            f"plates), got {list(colours)}"
        )


def _check_reach(slot_y: np.ndarray) -> None:
    for slot, y in enumerate(slot_y):
        reach = float(np.hypot(-BASE[0], y - BASE[1]))
        if reach > _REACH:
            raise ConfigError(
                f"make_dish_rack: slot {slot} lies {reach:.2f} m from the arm's base, beyond "
                f"its reach ({_REACH} m); use fewer slots (num_slots)"
            )
