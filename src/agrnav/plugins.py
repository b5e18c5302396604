"""Plug-ins: user code that registers worlds, methods or models, loaded by the CLI, the benchmark's
workers and Python entry points (README, "Plugging in your own world, method or planner").

Two ways in:

* `load_plugin(spec)`: `spec` is a path to a `.py` file or a dotted module name; importing it runs its
  `register_world` / `register_method` / `register_model` calls. `agrnav bench --plugin SPEC` (and
  `BenchConfig.plugins`) loads each plug-in in the main process before the config is checked and again
  in every worker process (the pool's initializer, each Ray task), so a trial in a worker sees the same
  registries. A file is imported under a module name derived from its resolved path
  (`plugin_module_name`), the same in every process, so its functions keep one module and qualified
  name and registering them again is quiet (the rule of `agrnav.registry`); a file already imported in
  this process is not run again.
* Entry points of installed distributions, groups `agrnav.worlds`, `agrnav.methods`, `agrnav.models`
  (`ENTRY_POINT_GROUPS`), loaded once per process and group when that registry is first listed or used
  (`world_names` / `make_world`, `method_names` / `make_method`, `model_names` / `build_model`). An entry
  point that names a module (`"pkg.worlds"`) is imported, and its decorators register; one that names a
  function (`"pkg.worlds:warehouse"`) is also registered under the entry point's name.

A plug-in that cannot be loaded (no such file or module, a syntax error, an exception while importing) is
a BadArgumentError naming the plug-in and the cause; a failing entry point is a BadConfigError naming the
distribution and the entry point (docs/CONTRACTS.md, "Plug-ins").
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import re
import sys
import traceback
from collections.abc import Callable, Iterable
from pathlib import Path
from types import ModuleType

from agrnav.errors import BadArgumentError, BadConfigError

#: Registry kind -> entry-point group.
ENTRY_POINT_GROUPS = {"worlds": "agrnav.worlds", "methods": "agrnav.methods", "models": "agrnav.models"}
#: Prefix of the module names that file plug-ins are imported under.
FILE_MODULE_PREFIX = "agrnav_plugin_"

_loaded_groups: set[str] = set()


def _is_file_spec(spec: str) -> bool:
    return spec.endswith(".py") or "/" in spec or "\\" in spec or Path(spec).is_file()


def normalize_plugin(spec: str) -> str:
    """The canonical form of a plug-in spec: a file's resolved absolute path, a module name as given.

    Raises BadArgumentError for a spec that is neither a string naming a `.py` file nor a dotted name."""
    if not isinstance(spec, str) or not spec.strip():
        raise BadArgumentError(f"plugin: expected a path to a .py file or a dotted module name, found {spec!r}")
    spec = spec.strip()
    if _is_file_spec(spec):
        path = Path(spec).expanduser().resolve()
        if path.suffix != ".py":
            raise BadArgumentError(f"plugin {spec!r}: expected a .py file, found a {path.suffix or 'suffix-less'} "
                                   f"path {str(path)!r}")
        return str(path)
    if not all(part.isidentifier() for part in spec.split(".")):
        raise BadArgumentError(f"plugin {spec!r}: expected a path to a .py file or a dotted module name "
                               f"(identifiers joined by dots), found neither")
    return spec


def plugin_module_name(path: str | Path) -> str:
    """The module name a file plug-in is imported under: its stem and a hash of its resolved path, so
    that every process (and every run) gives the same file the same name."""
    p = Path(path).expanduser().resolve()
    stem = re.sub(r"\W", "_", p.stem)
    return f"{FILE_MODULE_PREFIX}{stem}_{hashlib.sha1(str(p).encode()).hexdigest()[:12]}"


def _where_in(e: BaseException, path: str) -> str:
    """' (at FILE:LINE)' of the innermost traceback frame inside `path`, or of a SyntaxError."""
    if isinstance(e, SyntaxError) and e.lineno is not None:
        return f" (at {e.filename or path}:{e.lineno})"
    frames = [f for f in traceback.extract_tb(e.__traceback__) if f.filename == path]
    return f" (at {path}:{frames[-1].lineno})" if frames else ""


def _load_file(spec: str, path: str) -> ModuleType:
    name = plugin_module_name(path)
    if name in sys.modules:
        return sys.modules[name]
    if not Path(path).is_file():
        raise BadArgumentError(f"plugin {spec!r}: expected an existing .py file, found no file at {path!r}")
    module_spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(module_spec)
    # in sys.modules while it runs, as an imported module is (dataclasses and pickling look it up there)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except (Exception, SystemExit) as e:
        sys.modules.pop(name, None)
        raise BadArgumentError(f"plugin {spec!r}: expected a file that imports, found {type(e).__name__}: "
                               f"{e}{_where_in(e, path)}") from e
    return module


def _load_module(spec: str) -> ModuleType:
    try:
        return importlib.import_module(spec)
    except ModuleNotFoundError as e:
        if e.name is not None and (spec == e.name or spec.startswith(e.name + ".")):
            raise BadArgumentError(f"plugin {spec!r}: expected an importable module, found no module named "
                                   f"{e.name!r} on sys.path") from e
        raise BadArgumentError(f"plugin {spec!r}: expected a module that imports, found "
                               f"ModuleNotFoundError: {e}") from e
    except (Exception, SystemExit) as e:
        raise BadArgumentError(f"plugin {spec!r}: expected a module that imports, found {type(e).__name__}: "
                               f"{e}") from e


def load_plugin(spec: str) -> ModuleType:
    """Import plug-in `spec` (a `.py` file path or a dotted module name) once; returns the module.

    Idempotent: a file or module already imported in this process is returned as it is."""
    norm = normalize_plugin(spec)
    return _load_file(spec, norm) if _is_file_spec(spec.strip()) else _load_module(norm)


def load_plugins(specs: Iterable[str]) -> tuple[str, ...]:
    """Load every plug-in of `specs` in order; returns their canonical forms (`normalize_plugin`)."""
    if isinstance(specs, str):
        raise BadArgumentError(f"plugins: expected a list of plug-ins, found the string {specs!r}")
    out = []
    for spec in specs:
        load_plugin(spec)
        out.append(normalize_plugin(spec))
    return tuple(out)


# ----- entry points ------------------------------------------------------------------------------
def _entry_points(group: str) -> list:
    """The installed entry points of `group`, each once (a distribution found twice on sys.path,
    e.g. installed and on PYTHONPATH, lists its entry points twice)."""
    seen, out = set(), []
    for ep in importlib.metadata.entry_points(group=group):
        if (ep.name, ep.value) not in seen:
            seen.add((ep.name, ep.value))
            out.append(ep)
    return out


def _load_entry_point(ep, kind: str, register: Callable[[str, Callable], None]) -> None:
    dist = getattr(getattr(ep, "dist", None), "name", None) or "an unknown distribution"
    what = f"entry point {ep.name!r} = {ep.value!r} (group {ep.group!r}) of {dist}"
    try:
        obj = ep.load()
    except (Exception, SystemExit) as e:
        raise BadConfigError(f"{what}: expected it to import, found {type(e).__name__}: {e}") from e
    if isinstance(obj, ModuleType):
        return  # importing the module ran its decorators
    if not callable(obj):
        raise BadConfigError(f"{what}: expected a module or a callable to register as {kind[:-1]} "
                             f"{ep.name!r}, found {type(obj).__name__}")
    try:
        register(ep.name, obj)
    except BadArgumentError as e:
        raise BadConfigError(f"{what}: {e}") from e


def load_entry_points(kind: str, register: Callable[[str, Callable], None]) -> None:
    """Load the entry points of registry `kind` ('worlds', 'methods' or 'models'), once per process;
    `register(name, fn)` is the registry's own decorator applied to an entry point naming a callable (the
    registries pass it, so that this module imports none of them).

    The registries call this when first listed or used; a failing entry point raises each time (the
    group is marked loaded only when all of its entry points loaded)."""
    if kind not in ENTRY_POINT_GROUPS:
        raise BadArgumentError(f"load_entry_points.kind: expected one of {sorted(ENTRY_POINT_GROUPS)}, "
                               f"found {kind!r}")
    if kind in _loaded_groups:
        return
    _loaded_groups.add(kind)  # first, so a plug-in that lists the registry while loading does not recurse
    try:
        for ep in _entry_points(ENTRY_POINT_GROUPS[kind]):
            _load_entry_point(ep, kind, register)
    except BaseException:
        _loaded_groups.discard(kind)
        raise


__all__ = ["ENTRY_POINT_GROUPS", "load_entry_points", "load_plugin", "load_plugins", "normalize_plugin",
           "plugin_module_name"]
