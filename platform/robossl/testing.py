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

__all__ = ["compose_config", "record_figures"]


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


def record_figures(output_dir: str, *overrides: str) -> list:
    """Run ``robossl <overrides>`` in this process and check every figure its evaluators save.

    The run is the real one (composed config, :func:`robossl.runner.run`, the real
    evaluators on the real simulator and model); each figure is checked by
    :func:`robossl.figures.check_figure` on its matplotlib objects before it is saved.
    Returns the :class:`~robossl.figures.FigureRecord` of every saved figure. A chapter's
    figure test runs its evaluators on a tiny run this way and asserts per evaluator that
    it saved a figure and that none lacks anything.
    """
    from robossl import figures
    from robossl.runner import run

    cfg = compose_config(*overrides, f"paths.output_dir={output_dir}")
    with figures.recording() as records:
        run(cfg)
    return records
