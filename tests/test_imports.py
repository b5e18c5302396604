"""Every name a package or module exports in `__all__` can be imported.

Packages with a lazy `__getattr__` (agrnav.mapping, agrnav.sim) only fail when a name is asked for,
so each name is fetched with getattr. Modules are found on disk (pkgutil.iter_modules), so walking
the tree imports nothing by itself; the test of a module imports it, torch only for perception and
training.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

import pytest

import agrnav


def _walk(path: list[str], prefix: str) -> list[tuple[str, bool]]:
    out = []
    for info in pkgutil.iter_modules(path, prefix):
        if info.name.endswith(".__main__"):
            continue  # running it is the CLI
        out.append((info.name, info.ispkg))
        if info.ispkg:
            sub = Path(path[0]) / info.name.rsplit(".", 1)[1]
            out += _walk([str(sub)], info.name + ".")
    return out


MODULES = [("agrnav", True)] + _walk(list(agrnav.__path__), "agrnav.")
PACKAGES = [name for name, ispkg in MODULES if ispkg]


def test_the_walk_finds_the_packages():
    assert {"agrnav.mapping", "agrnav.sim", "agrnav.planning", "agrnav.perception", "agrnav.world"} <= set(PACKAGES)


@pytest.mark.parametrize("name", PACKAGES)
def test_package_exports_resolve(name):
    mod = importlib.import_module(name)
    missing = [n for n in getattr(mod, "__all__", ()) if not _resolves(mod, n)]
    assert missing == [], f"{name}.__all__ names that do not resolve: {missing}"


@pytest.mark.parametrize("name", [n for n, ispkg in MODULES if not ispkg])
def test_module_exports_resolve(name):
    mod = importlib.import_module(name)
    missing = [n for n in getattr(mod, "__all__", ()) if not hasattr(mod, n)]
    assert missing == [], f"{name}.__all__ names that do not exist: {missing}"


def _resolves(mod, name: str) -> bool:
    try:
        getattr(mod, name)
    except (AttributeError, ImportError):
        return False
    return True


def test_mapping_traverse_is_the_shared_voxel_walk():
    from agrnav.mapping import traverse
    from agrnav.traversal import traverse as walk

    assert traverse is walk


def test_lazy_packages_refuse_unknown_names():
    for name in ("agrnav.mapping", "agrnav.sim"):
        with pytest.raises(AttributeError):
            importlib.import_module(name).no_such_name  # noqa: B018 - the lookup is the test
