"""The one rule of the name registries (worlds, methods, models): registering a name again with the same
function (the same module and qualified name, e.g. a notebook cell run twice, or a plug-in imported
in a worker) replaces it quietly; a different function under a taken name is an error naming both."""

from __future__ import annotations

from collections.abc import Callable

from agrnav.errors import BadArgumentError


def _where(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def register(registry: dict[str, Callable], kind: str, name: str, fn: Callable) -> None:
    """Put `fn` under `name` in `registry` (see the module docstring); `kind` names the registry."""
    if not isinstance(name, str) or not name:
        raise BadArgumentError(f"{kind} name: expected a non-empty string, found {name!r}")
    old = registry.get(name)
    if old is not None and old is not fn and _where(old) != _where(fn):
        raise BadArgumentError(f"{kind} {name!r}: already registered by {_where(old)}, found a second "
                               f"registration by {_where(fn)}; pick another name")
    registry[name] = fn
