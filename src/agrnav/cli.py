"""The one `agrnav` command. Each subcommand is a thin wrapper over a library function."""

from __future__ import annotations

import argparse
import sys

from agrnav import __version__
from agrnav.errors import AgrnavError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="agrnav", description=__doc__)
    parser.add_argument("--version", action="version", version=f"agrnav {__version__}")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except AgrnavError as e:
        print(f"agrnav: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
