"""romexp's Hydra search path plugin: the user's config directories after the package's configs.

Hydra discovers it in the ``hydra_plugins`` namespace package (shipped in romexp's wheel) and
calls it for every Hydra application of the environment; it changes only the search paths that
hold romexp's own ``romexp/conf`` (the ``romexp`` and ``romexp-skill`` commands, and the compose
API on that directory). It appends, after the package's configs, each directory of
``$ROMEXP_CONF_DIR`` and then ``conf/`` of the current working directory
(``romexp.paths.user_conf_dirs``; docs/configuration.md), so a preset ``conf/experiment/foo.yaml``
is the option ``experiment=foo`` and a component ``conf/planner/bar.yaml`` is ``planner=bar``.
It also registers the configs' resolvers ``${romexp.cache_dir:}`` and ``${romexp.data_dir:}``
(``romexp.paths.register_resolvers``), so a config composed through the compose API resolves
without importing ``romexp.app`` first.
"""

from __future__ import annotations

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

PROVIDER = "romexp-user-conf"


class RomexpSearchPathPlugin(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        from romexp.paths import is_romexp_search_path, register_resolvers, user_conf_dirs

        if not is_romexp_search_path([e.path for e in search_path.get_path()]):
            return
        register_resolvers()
        for d in user_conf_dirs():
            search_path.append(provider=PROVIDER, path=f"file://{d}")
