"""The one `agrnav` command. Each subcommand is a thin wrapper over a library function.

Heavy modules (torch, numba-compiled kernels, matplotlib) are imported inside the handlers so
that `agrnav --help` answers at once.

Each group of subcommands is one module holding its handlers and its parser: `data` (`agrnav data synth |
loop`), `ssc` (`agrnav ssc evaluate | train | train-fine | speed | export`), `real_data` (`agrnav predict`,
`agrnav replay`), `bench` (`agrnav plan`, `bench`, `figures`, `demo`, `list`); `common` holds the argument
types and helpers they share. `build_parser` puts the groups together and `main` runs the command.
"""

from __future__ import annotations

import argparse
import os
import sys

from agrnav import __version__
from agrnav.cli.bench import _add_plan_command, _add_run_commands
from agrnav.cli.data import _add_data_commands
from agrnav.cli.real_data import _add_predict_command, _add_replay_command
from agrnav.cli.ssc import _add_ssc_commands, format_speed_table
from agrnav.errors import AgrnavError


def build_parser(config_flags: bool = True) -> argparse.ArgumentParser:
    """The `agrnav` parser; `config_flags=False` leaves out the generated setting flags of `agrnav bench`,
    `agrnav replay` and `agrnav data loop` (~100; building them imports the planner) and `agrnav ssc train`
    (building them imports torch), for a command line that is none of these."""
    parser = argparse.ArgumentParser(prog="agrnav", description="Air-ground robot navigation in occlusion-prone "
                                     "places: scene completion, map update, planning, benchmark.")
    parser.add_argument("--version", action="version", version=f"agrnav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_data_commands(sub, config_flags)
    _add_ssc_commands(sub, config_flags)
    _add_predict_command(sub)
    _add_replay_command(sub, config_flags)
    _add_plan_command(sub)
    _add_run_commands(sub, config_flags)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(config_flags=argv[:1] in (["bench"], ["replay"])
                          or argv[:2] in (["ssc", "train"], ["data", "loop"]))
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        # `agrnav`, `agrnav data`, `agrnav ssc`: show the help of the level reached.
        name = args.command
        if name is None:
            parser.print_help()
        else:
            parser.parse_args([name, "--help"])
        return 0
    try:
        return int(args.func(args) or 0)
    except AgrnavError as e:
        print(f"agrnav: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `agrnav list | head`: the reader left; quiet, as other command-line tools are
        # stdout is gone: point it at devnull so the interpreter's final flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


__all__ = ["build_parser", "format_speed_table", "main"]
