"""Frozen dataclass configs: YAML in and out, strict keys, named presets.

Every config in the package is a frozen dataclass whose fields carry their unit in the name
(`voxel_m`, `max_vel_mps`). Field docs live in `field(metadata={"help": ...})` so the CLI can show
them. Loading is strict in the nanoGPT spirit: an unknown key is an error that names it, and a
value of the wrong type is an error that names the field, the expected type and the value found.

    @dataclass(frozen=True)
    class CameraConfig:
        width_px: int = field(default=640, metadata={"help": "image width"})

    cfg = from_dict(CameraConfig, {"width_px": 320}, source="camera.yaml")
    save_yaml(cfg, "out/camera.yaml");  load_yaml(CameraConfig, "out/camera.yaml") == cfg

Presets are registered by name per config class (`register_preset`) and looked up with `preset`.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import yaml

from agrnav.errors import BadConfigError

T = TypeVar("T")

_PRESETS: dict[type, dict[str, Callable[[], Any]]] = {}


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


#: The words YAML 1.1 reads as True / False (a Literal field that has one of them as a name gets it back).
_YAML_BOOL_WORDS = {True: ("y", "yes", "true", "on"), False: ("n", "no", "false", "off")}


def _convert(value: Any, tp: Any, where: str) -> Any:
    """Convert a YAML value to the annotated type `tp`, or raise naming `where`."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, where)
            except BadConfigError as e:
                errors.append(str(e))
        raise BadConfigError(f"{where}: expected {tp}, found {value!r}")
    if typing.get_origin(tp) is typing.Literal:
        if isinstance(value, bool):  # YAML 1.1 reads on / off / yes / no as booleans: back to the name
            names = [a for a in args if isinstance(a, str) and a.lower() in _YAML_BOOL_WORDS[value]]
            value = names[0] if len(names) == 1 else value
        if value not in args:
            raise BadConfigError(f"{where}: expected one of {list(args)}, found {value!r}")
        return value
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise BadConfigError(f"{where}: expected a mapping for {_type_name(tp)}, found {value!r}")
        return from_dict(tp, value, source=where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise BadConfigError(f"{where}: expected a list, found {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if args and len(args) != len(value):
            raise BadConfigError(f"{where}: expected {len(args)} items, found {len(value)} ({value!r})")
        return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is dict:
        if not isinstance(value, dict):
            raise BadConfigError(f"{where}: expected a mapping, found {value!r}")
        kt, vt = args if args else (Any, Any)
        return {_convert(k, kt, f"{where} key"): _convert(v, vt, f"{where}[{k!r}]") for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise BadConfigError(f"{where}: expected bool, found {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise BadConfigError(f"{where}: expected int, found {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise BadConfigError(f"{where}: expected float, found {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise BadConfigError(f"{where}: expected str, found {value!r}")
        return value
    if isinstance(tp, type) and not isinstance(value, tp):
        raise BadConfigError(f"{where}: expected {_type_name(tp)}, found {value!r}")
    return value


def from_dict(cls: type[T], data: dict, source: str = "<dict>") -> T:
    """Build config `cls` from a plain mapping; unknown keys and wrong types raise BadConfigError."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    if not isinstance(data, dict):
        raise BadConfigError(f"{source}: expected a mapping for {cls.__name__}, found {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise BadConfigError(
            f"{source}: unknown key(s) {unknown} for {cls.__name__}; expected keys: {sorted(fields)}")
    kwargs = {name: _convert(value, hints[name], f"{source}: {cls.__name__}.{name}")
              for name, value in data.items()}
    try:
        return cls(**kwargs)
    except BadConfigError:
        raise
    except (TypeError, ValueError) as e:
        raise BadConfigError(f"{source}: {cls.__name__}: {e}") from None


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    return value


def to_dict(cfg: Any) -> dict:
    """A plain (YAML/JSON-safe) mapping of a config dataclass, nested configs included."""
    return _plain(cfg)


def load_yaml(cls: type[T], path: str | Path) -> T:
    """Load config `cls` from a YAML file; a missing file, bad YAML or unknown key names the file."""
    p = Path(path)
    if not p.is_file():
        raise BadConfigError(f"{p}: config file not found")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise BadConfigError(f"{p}: not valid YAML ({e})") from None
    if data is None:
        data = {}
    return from_dict(cls, data, source=str(p))


def save_yaml(cfg: Any, path: str | Path) -> Path:
    """Write a config as YAML (keys in field order); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
    return p


def replace(cfg: T, **changes: Any) -> T:
    """`dataclasses.replace` with the same strict checking as `from_dict`."""
    merged = {**{f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.init}, **changes}
    return from_dict(type(cfg), merged, source=f"replace({type(cfg).__name__})")


def register_preset(cls: type, name: str) -> Callable[[Callable[[], T]], Callable[[], T]]:
    """Decorator: register a zero-argument factory as preset `name` of config class `cls`."""
    def deco(fn: Callable[[], T]) -> Callable[[], T]:
        table = _PRESETS.setdefault(cls, {})
        if name in table:
            raise ValueError(f"preset {name!r} of {cls.__name__} registered twice")
        table[name] = fn
        return fn
    return deco


def preset(cls: type[T], name: str) -> T:
    """The named preset of config class `cls`; an unknown name lists the known ones."""
    table = _PRESETS.get(cls, {})
    if name not in table:
        raise BadConfigError(f"unknown preset {name!r} for {cls.__name__}; known presets: {sorted(table)}")
    return table[name]()


def preset_names(cls: type) -> list[str]:
    return sorted(_PRESETS.get(cls, {}))


def field_help(cls: type) -> dict[str, str]:
    """Field name -> help text from `metadata={"help": ...}` (used by the CLI)."""
    return {f.name: f.metadata.get("help", "") for f in dataclasses.fields(cls)}


# ----- every field as a command-line flag ------------------------------------------------------
def leaf_fields(cls: type, prefix: str = "") -> list[tuple[str, Any, Any, str]]:
    """(dotted name, annotated type, default, help) of every field of dataclass `cls` that is not itself
    a dataclass; nested dataclass fields are walked (`search.max_nodes`)."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = f"{prefix}{f.name}"
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out += leaf_fields(tp, name + ".")
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:
            default = None
        out.append((name, tp, default, f.metadata.get("help", "")))
    return out


def flag_name(dotted: str) -> str:
    """`episode.dt_s` -> `--episode.dt-s` (the flag of a dotted field)."""
    return "--" + dotted.replace("_", "-")


def add_field_flags(parser, cls: type, prefix: str) -> None:
    """One `--PREFIX.FIELD` flag per leaf field of `cls`, its help text from the field's metadata; a
    flag takes a YAML value (`0.3`, `null`, `[64, 64, 16]`, `{9: 1.7}`), checked as the YAML file's
    value would be. The flags land in `args.config_fields` as {dotted name: text}."""
    group = parser.add_argument_group(f"{prefix} settings ({cls.__name__}; YAML values)")
    for dotted, _tp, default, help_ in leaf_fields(cls, prefix + "."):
        group.add_argument(flag_name(dotted), dest=f"config_field:{dotted}", metavar="V", default=None,
                           help=f"{help_} (default {default!r})" if help_ else f"(default {default!r})")


def field_flag_values(args) -> dict[str, str]:
    """{dotted name: text} of the field flags given on the command line (see `add_field_flags`)."""
    return {k.split(":", 1)[1]: v for k, v in vars(args).items() if k.startswith("config_field:") and v is not None}


def parse_field_text(text: str, tp: Any, where: str) -> Any:
    """The value a command line gives field type `tp` as `text` (a flag's value or `--override key=text`): YAML,
    except that string fields keep the text as written (a sequence named '08' stays '08', not the integer 8),
    a list of strings may be written `a,b` or `[a, b]`, and a float written `1e-6` (a string to YAML 1.1) is a
    float. The result is then typed and checked like the same key in a YAML file (`_convert`)."""
    import yaml

    args = typing.get_args(tp)
    stripped = text.strip()
    is_null = stripped in ("null", "~", "None", "")
    if tp is str or (str in args and type(None) in args):
        return None if is_null and type(None) in args else text
    if typing.get_origin(tp) is typing.Literal and args and all(isinstance(a, str) for a in args):
        return stripped.strip("'\"")  # one of the names as written: YAML 1.1 would make `off` False
    if any(typing.get_origin(a) is tuple and typing.get_args(a)[:1] == (str,) for a in (tp, *args)):
        if is_null and type(None) in args:
            return None
        inner = stripped[1:-1] if stripped.startswith("[") and stripped.endswith("]") else stripped
        return [v.strip().strip("'\"") for v in inner.split(",") if v.strip()]
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise BadConfigError(f"{where}: expected a YAML value, found {text!r} ({e})") from None
    if isinstance(value, str) and (float in args or tp is float):
        try:  # YAML 1.1 reads "1e-6" (no dot) as a string
            return float(value)
        except ValueError:
            pass
    return value


def apply_fields(cfg: T, values: dict[str, str], prefix: str) -> T:
    """`cfg` with the dotted fields under `prefix` set from their YAML texts (typed and checked as in a
    YAML file; an unknown name or a wrong type raises BadConfigError naming the flag)."""
    leaves = {name: tp for name, tp, _d, _h in leaf_fields(type(cfg), prefix + ".")}
    for dotted, text in values.items():
        if not dotted.startswith(prefix + "."):
            continue
        if dotted not in leaves:
            raise BadConfigError(f"{flag_name(dotted)}: expected one of {sorted(map(flag_name, leaves))}")
        raw = parse_field_text(text, leaves[dotted], flag_name(dotted))
        value = _convert(raw, leaves[dotted], flag_name(dotted))
        cfg = _set_path(cfg, dotted[len(prefix) + 1:].split("."), value, flag_name(dotted))
    return cfg


def _set_path(cfg: Any, path: list[str], value: Any, where: str) -> Any:
    if len(path) == 1:
        try:
            return dataclasses.replace(cfg, **{path[0]: value})
        except (TypeError, ValueError) as e:
            raise BadConfigError(f"{where}: {e}") from None
    inner = _set_path(getattr(cfg, path[0]), path[1:], value, where)
    return dataclasses.replace(cfg, **{path[0]: inner})
