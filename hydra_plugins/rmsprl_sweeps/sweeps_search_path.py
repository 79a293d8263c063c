"""The grid searches of ``rmsprl/sweeps/`` on rmsprl's config search path.

A sweep file is a primary config (``-cn two_door_rm_sprl``) that extends the app's
``config``; Hydra looks for a primary config before it reads any ``hydra.searchpath``, so the
sweeps' package is added here, and only for rmsprl's app (Hydra runs every installed search
path plugin for every app).
"""

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

APP_CONFIGS = ("pkg://rmsprl.conf", "pkg://rmsprl/conf")
SWEEPS = "pkg://rmsprl.sweeps"


class RmsprlSweepsSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        paths = [element.path for element in search_path.get_path()]
        is_rmsprl = any(
            path in APP_CONFIGS or str(path).rstrip("/").endswith("/rmsprl/conf") for path in paths
        )
        if is_rmsprl and SWEEPS not in paths:
            search_path.append(provider="rmsprl-sweeps", path=SWEEPS)
