"""What the subcommands share: argument types (whole numbers, positive numbers, comma-separated lists),
JSON on standard output, and the `--plugin` flag with its loading."""

from __future__ import annotations

import argparse
import json


def _whole(text: str, least: int) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, found {text!r}") from None
    if n < least:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {least}, found {n}")
    return n


def _positive_int(text: str) -> int:
    return _whole(text, 1)


def _nonnegative_int(text: str) -> int:
    return _whole(text, 0)


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, found {text}")
    return v


def _csv_list(text: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list, found {text!r}")
    return items


def _trial_list(text: str) -> list[int]:
    """'0,5' -> [0, 5] (whole numbers >= 0)."""
    return [_nonnegative_int(t) for t in _csv_list(text)]


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, default=str))


def _add_plugin_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plugin", action="append", metavar="FILE.py|MODULE",
                   help="import this .py file or dotted module first, so its register_world / register_method / "
                        "register_model calls take effect (repeatable)")


def _add_setting_flags(p: argparse.ArgumentParser) -> None:
    """Every episode and planner setting as a flag (`--episode.*`, `--planner.*`), generated from the dataclasses
    (`config.add_field_flags`); `agrnav bench`, `agrnav data loop` and `agrnav replay` take them."""
    from agrnav.config import add_field_flags
    from agrnav.planning.planner import PlannerConfig
    from agrnav.sim.episode_config import EpisodeConfig

    add_field_flags(p, EpisodeConfig, "episode")
    add_field_flags(p, PlannerConfig, "planner")


def _load_plugins(args) -> None:
    from agrnav.plugins import load_plugins

    load_plugins(args.plugin or ())
