"""Test helpers for plugin authors: the run config as the CLI composes it, in this process.

A plugin's tests check that its experiments compose as documented (the sizes a paper
experiment sets, the options a shipped model was trained with) without paying for a CLI
subprocess. Hydra keeps global state between compositions, so each call here starts and
ends with a clean slate and tests stay independent of their order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omegaconf import DictConfig

__all__ = ["compose_config"]


def compose_config(*overrides: str, hydra_config: bool = False) -> DictConfig:
    """``robossl <overrides>``'s config, from the core's and every installed plugin's configs.

    Args:
        overrides: command-line overrides, e.g. ``"experiment=ggik/panda"``.
        hydra_config: also return the ``hydra`` node (run dirs, sweeper, launcher).
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="robossl.conf", version_base="1.3"):
            return compose("config", overrides=list(overrides), return_hydra_config=hydra_config)
    finally:
        GlobalHydra.instance().clear()
