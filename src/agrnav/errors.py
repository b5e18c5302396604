"""The project's small exception hierarchy.

Every error names what was wrong (a file, an argument, a config key), what was expected and what
was found, so that a user can fix the input without reading the code.
"""

from __future__ import annotations


class AgrnavError(Exception):
    """Base class of every error this package raises on purpose."""


class BadArgumentError(AgrnavError, ValueError):
    """A function or CLI argument has a wrong value, shape or type."""


class BadInputFileError(AgrnavError, ValueError):
    """A file on disk is missing, truncated or holds values outside the format."""


class BadConfigError(AgrnavError, ValueError):
    """A configuration (YAML file or dataclass) has an unknown key, a wrong type or a bad value."""


class CheckpointMismatchError(AgrnavError):
    """A checkpoint does not fit the model it is loaded into (keys, shapes, architecture)."""


def expect(condition: bool, what: str, expected: object, found: object,
           error: type[AgrnavError] = BadArgumentError) -> None:
    """Raise `error` naming `what`, the expected and the found value, unless `condition` holds."""
    if not condition:
        raise error(f"{what}: expected {expected}, found {found}")


def install_hint(extra: str) -> str:
    """The install line of an optional extra, as the README gives it (torch pinned by constraints.txt): the one
    wording every "optional package missing" error uses."""
    return f'pip install -c constraints.txt -e ".[{extra}]"'



def is_real(value: object) -> bool:
    """Whether `value` is an int or a float and not a bool (True is an int in Python, and a setting of True
    where a number belongs is a mistake to name, not 1): the one number test of the checks that name bad
    values."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)
