"""`agrnav plan`, `bench`, `figures`, `demo`, `list`: the commands over the registered worlds, methods and
planners; `agrnav bench` gets one flag per BenchConfig field, generated from the dataclass."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from agrnav.cli.common import _add_plugin_flag, _add_setting_flags, _csv_list, _load_plugins, _print_json, _trial_list
from agrnav.config import field_flag_values


def _cmd_plan(args) -> int:
    from agrnav.bench.plan_demo import plan_world

    summary = plan_world(args.world, seed=args.seed, method=args.method, observed_only=args.observed_only,
                         out_dir=args.out)
    _print_json(summary)
    return 0


def _cmd_bench(args) -> int:
    from agrnav.bench.navigation import bench_config_from_args, run_benchmark

    values = {f.name: getattr(args, f.name) for f in _bench_flag_fields()}
    cfg = bench_config_from_args(config_file=args.config, fields=field_flag_values(args), plugins=args.plugin,
                                 **values)
    out = run_benchmark(cfg, progress=True)
    summary = Path(out) / "summary.md"
    if summary.is_file():
        print(summary.read_text())
    print(f"results in {out}")
    return 0


def _cmd_figures(args) -> int:
    from agrnav.bench.figures import redraw_figures

    paths = redraw_figures(args.run_dir, trials=args.trials)
    _print_json({"figures": [str(p) for p in paths]})
    return 0


def _cmd_demo(args) -> int:
    from agrnav.bench.figures import demo

    _load_plugins(args)
    summary = demo(args.out, seed=args.seed, env=args.env, method=args.method, rerun=args.rerun)
    _print_json(summary)
    return 0


def _cmd_list(args) -> int:
    _load_plugins(args)
    from agrnav.world.generators import world_names

    print("worlds:  ", ", ".join(world_names()))
    try:
        from agrnav.sim.methods import method_names

        print("methods: ", ", ".join(method_names()))
    except ImportError:
        pass
    try:
        from agrnav.perception import model_names

        print("models:  ", ", ".join(model_names()))
    except ImportError:
        pass
    return 0


def _add_plan_command(sub) -> None:
    """`agrnav plan`."""
    p = sub.add_parser("plan", help="map a world from a few camera frames, plan start -> goal, write PNG + JSON")
    p.add_argument("--world", default="square_room", help="registered world (agrnav list)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", default="agrnav",
                   help="registered method whose planner plans (agrnav list; the benchmark's planner, no network)")
    p.add_argument("--observed-only", action="store_true",
                   help="plan on the map built from camera frames (default: the full voxelised world)")
    p.add_argument("--out", default="out/plan", help="output folder (default out/plan)")
    p.set_defaults(func=_cmd_plan)



#: BenchConfig fields whose flag keeps the shorter name it always had (the long one works too).
_BENCH_FLAG_ALIASES = {"out_dir": "--out", "checkpoints_dir": "--checkpoints"}
#: BenchConfig fields that are not top-level flags: nested settings (their own --episode.* / --planner.* flags)
#: and the plug-ins (--plugin, shared with the other commands).
_BENCH_NOT_FLAGS = ("episode", "planner", "plugins")


def _bench_flag_fields() -> list:
    from agrnav.bench.bench_config import BenchConfig

    return [f for f in dataclasses.fields(BenchConfig) if f.name not in _BENCH_NOT_FLAGS]


def _add_bench_flags(p: argparse.ArgumentParser) -> None:
    """One flag per top-level BenchConfig field, generated from the dataclass (its help text and default; lists
    comma-separated, booleans as switches), so that the command line and the YAML config cannot drift apart."""
    import typing

    from agrnav.bench.bench_config import BenchConfig

    hints = typing.get_type_hints(BenchConfig)
    for f in _bench_flag_fields():
        tp, names = hints[f.name], [f"--{f.name.replace('_', '-')}"]
        if f.name in _BENCH_FLAG_ALIASES:
            names.insert(0, _BENCH_FLAG_ALIASES[f.name])
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        kw: dict = {"dest": f.name, "default": None, "help": f"{f.metadata.get('help', '')} (default {default!r})"}
        args = typing.get_args(tp)
        if tp is bool:
            kw["action"] = "store_true" if default is False else argparse.BooleanOptionalAction
        elif typing.get_origin(tp) is typing.Literal:  # checked by BenchConfig's validate, the one rule
            kw["metavar"] = "|".join(args)
        elif typing.get_origin(tp) is tuple:
            kw.update(type=_trial_list if args[0] is int else _csv_list, metavar="A,B")
        elif tp is int:
            kw["type"] = int
        elif tp is float:
            kw["type"] = float
        p.add_argument(*names, **kw)


def _add_run_commands(sub, config_flags: bool = True) -> None:
    """`agrnav bench`, `figures`, `demo`, `list`; `config_flags` as in `build_parser`."""
    p = sub.add_parser("bench", help="the navigation benchmark (the paper's Table 1)")
    if config_flags:
        _add_bench_flags(p)
    p.add_argument("--config", help="YAML BenchConfig; command-line flags override it")
    _add_plugin_flag(p)  # BenchConfig.plugins: loaded here and in every worker
    if config_flags:  # every episode and planner setting as a flag, generated from the dataclasses
        _add_setting_flags(p)
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("figures", help="draw a benchmark run's figures again from its saved traces, for chosen trials")
    p.add_argument("run_dir", help="the run folder (results.jsonl, config.yaml, traces/)")
    p.add_argument("--trials", type=_trial_list, metavar="N,M",
                   help="trials to draw (default: the run's figure_trials); each needs a saved trace")
    p.set_defaults(func=_cmd_figures)

    p = sub.add_parser("demo", help="one AGRNav episode in the square room: a figure and a short summary")
    p.add_argument("--out", default="out/demo")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env", default="square_room", help="registered world (default square_room)")
    p.add_argument("--method", default="agrnav", help="registered method (default agrnav)")
    p.add_argument("--rerun", metavar="FILE.rrd", help="also write the episode's 3D recording (world, maps, "
                   "predictions, ESDF slice, plans, robot over sim time) to this file; open it with `rerun FILE.rrd` "
                   "(optional extra viewer)")
    _add_plugin_flag(p)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("list", help="registered worlds, methods and models")
    _add_plugin_flag(p)
    p.set_defaults(func=_cmd_list)
