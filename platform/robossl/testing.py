"""Test helpers for plugin authors: the run config as the CLI composes it, in this process.

A plugin's tests check that its experiments compose as documented (the sizes a paper
experiment sets, the options a shipped model was trained with) without paying for a CLI
subprocess. Hydra keeps global state between compositions, so each call here starts and
ends with a clean slate and tests stay independent of their order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omegaconf import DictConfig

__all__ = [
    "assert_readable_figures",
    "compose_config",
    "plugin_evaluators",
    "record_figures",
    "record_tiny_runs",
]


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


def plugin_evaluators(plugin: str) -> list[str]:
    """Every installed evaluator of ``plugin`` (entry points ``<plugin>.<name>``), sorted: what
    a plugin's figure test parametrises over, so a new evaluator is tested without a new line."""
    from robossl import registry

    return sorted(
        s.name for s in registry.list_plugins("evaluator") if s.name.startswith(f"{plugin}.")
    )


def record_tiny_runs(root: Path, runs: Mapping[str, Sequence[str]]) -> list:
    """:func:`record_figures` of each named run (``name -> overrides``) under ``root``, the
    runs sharing one dataset cache; the records of every figure they saved."""
    cache = f"paths.cache_dir={root / 'cache'}"
    found = []
    for name, overrides in runs.items():
        found += record_figures(str(root / name), *overrides, cache)
    return found


def assert_readable_figures(records: list, evaluator: str, runs: Mapping[str, object]) -> None:
    """Assert that ``evaluator`` (``<plugin>.<name>``) saved a figure in the recorded ``runs``
    and that none of its figures lacks anything :func:`robossl.figures.check_figure` asks."""
    from robossl.figures import summarise_problems

    mine = [r for r in records if r.evaluator == evaluator]
    assert mine, f"{evaluator} saved no figure in the tiny runs {sorted(runs)}"
    problems = summarise_problems(mine)
    assert not problems, problems
