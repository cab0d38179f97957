"""Hydra SearchPathPlugin: appends each installed plugin's config package.

Lives in the ``hydra_plugins`` namespace package, where Hydra looks for plugins.
Reads entry-point metadata only; no plugin module is imported.
"""

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from robossl.registry import config_packages


class RobosslSearchPathPlugin(SearchPathPlugin):
    """Adds ``pkg://<package>`` for every ``robossl.configs`` entry point."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for distribution, package in config_packages():
            search_path.append(provider=f"robossl:{distribution}", path=f"pkg://{package}")
