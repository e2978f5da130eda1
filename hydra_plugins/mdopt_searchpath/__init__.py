"""Puts every installed mdopt plugin's config groups on Hydra's search path.

A system plugin names its config package in its ``System`` registration; installing the
plugin is then enough for ``system=<name>`` (and the plugin's own groups) to work.
"""

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin


class MdoptSearchPathPlugin(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        from mdopt.registry import registry
        from mdopt.sweep import register_resolvers

        register_resolvers()  # mdopt's configs use its resolvers wherever Hydra loads them

        for package in registry().config_packages():
            search_path.append(provider=f"mdopt:{package}", path=f"pkg://{package}")
