"""The benchmark's settings (`BenchConfig`) and their checks (`validate`, `bench_config_from_args`).

What a run does with them is agrnav.bench.navigation; every field is documented by its help text, which the
command line shows (`agrnav bench --help`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

from agrnav.config import load_yaml
from agrnav.errors import BadArgumentError
from agrnav.planning.planner import PlannerConfig
from agrnav.sim.episode import EpisodeConfig
from agrnav.world.generators import BENCHMARK_SEED_LIMIT

#: BenchConfig.perception_dtype's choices: the Predictor's DTYPE_CHOICES, spelled out here so that the
#: benchmark does not import torch (a test keeps the two equal).
PERCEPTION_DTYPES = ("auto", "fp32", "bf16", "fp16")


@dataclass(frozen=True)
class BenchConfig:
    """What to run and where; every field has a default that finishes in a few minutes here."""

    envs: tuple[str, ...] = field(default=("square_room", "corridor"), metadata={"help": "worlds to run"})
    methods: tuple[str, ...] = field(default=("fan", "zhang", "agrnav_nopred", "opnet", "agrnav"), metadata={
        "help": "navigation methods (agrnav.sim.methods registry)"})
    trials: int = field(default=3, metadata={"help": "trials per world and method (100 = the paper's protocol)"})
    seed: int = field(default=0, metadata={"help": "benchmark seed; trial i uses world seed seed + i"})
    workers: int = field(default=2, metadata={"help": "parallel worker processes (1 = in this process)"})
    out_dir: str = field(default="runs/bench", metadata={"help": "output folder"})
    resume: bool = field(default=False, metadata={"help": "skip trials already in out_dir/results.jsonl"})
    keep_errors: bool = field(default=False, metadata={
        "help": "on resume, keep error and trial_timeout rows instead of running those trials again"})
    trial_time_limit_s: float = field(default=300.0, metadata={
        "help": "wall-clock limit of one trial; past it the trial is recorded as trial_timeout, s"})
    backend: Literal["process", "ray"] = field(default="process", metadata={
        "help": "'process' (local process pool) or 'ray' (a Ray cluster, optional extra agrnav[dist])"})
    address: str | None = field(default=None, metadata={"help": "Ray cluster address (backend ray; None = local)"})
    trace_trials: int = field(default=1, metadata={"help": "save robot paths of the first N trials for figures"})
    figure_trials: tuple[int, ...] = field(default=(0,), metadata={
        "help": "trials whose paths and heights are drawn in figures/ (their traces are saved as well)"})
    plots: bool = field(default=True, metadata={"help": "draw the figures after the run"})
    confidence: float = field(default=0.95, metadata={"help": "confidence level of the summary's intervals"})
    checkpoints_dir: str | None = field(default=None, metadata={
        "help": "folder holding sconet/ and opnet/ checkpoints (None = the shipped ones)"})
    perception_dtype: Literal["auto", "fp32", "bf16", "fp16"] = field(default="auto", metadata={
        "help": "precision of the networks (auto = bf16 on a CPU with native bf16, else fp32; docs/decisions.md)"})
    episode: EpisodeConfig = field(default_factory=EpisodeConfig, metadata={"help": "simulation settings"})
    planner: PlannerConfig | None = field(default=None, metadata={
        "help": "PlannerConfig of the kinodynamic methods, not fan (null = the simulator's, sim_planner_config)"})
    plugins: tuple[str, ...] = field(default=(), metadata={
        "help": "plug-ins (.py files, stored resolved, or dotted module names) loaded in this process and in every "
                "worker before the trials; a resumed run must name the same ones (agrnav.plugins)"})


def validate(cfg: BenchConfig) -> BenchConfig:
    """Raise BadArgumentError naming the field for anything that cannot run (docs/bad_inputs.md row 27).

    Loads `cfg.plugins` first (their worlds and methods are then known) and returns `cfg` with them in
    their canonical form (files as resolved paths)."""
    from agrnav.plugins import load_plugins
    from agrnav.sim.methods import method_names
    from agrnav.world.generators import world_names

    if isinstance(cfg.plugins, str) or not isinstance(cfg.plugins, (tuple, list)):
        raise BadArgumentError(f"plugins: expected a list of .py files or module names, found {cfg.plugins!r}")
    cfg = dataclasses.replace(cfg, plugins=load_plugins(cfg.plugins))

    if isinstance(cfg.trials, bool) or not isinstance(cfg.trials, int) or cfg.trials <= 0:
        raise BadArgumentError(f"trials: expected a whole number > 0, found {cfg.trials!r}")
    if isinstance(cfg.seed, bool) or not isinstance(cfg.seed, int) or cfg.seed < 0:
        raise BadArgumentError(f"seed: expected a whole number >= 0, found {cfg.seed!r}")
    if cfg.seed + cfg.trials > BENCHMARK_SEED_LIMIT:
        raise BadArgumentError(f"seed + trials: expected <= {BENCHMARK_SEED_LIMIT} (benchmark seed band), "
                               f"found {cfg.seed} + {cfg.trials}")
    if isinstance(cfg.workers, bool) or not isinstance(cfg.workers, int) or cfg.workers < 1:
        raise BadArgumentError(f"workers: expected a whole number >= 1, found {cfg.workers!r}")
    if not (isinstance(cfg.trial_time_limit_s, (int, float)) and cfg.trial_time_limit_s > 0
            and math.isfinite(cfg.trial_time_limit_s)):
        raise BadArgumentError(f"trial_time_limit_s: expected a finite number > 0, found {cfg.trial_time_limit_s!r}")
    if cfg.backend not in ("process", "ray"):
        raise BadArgumentError(f"backend: expected 'process' or 'ray', found {cfg.backend!r}")
    if cfg.address is not None and cfg.backend != "ray":
        raise BadArgumentError(f"address: only used with backend 'ray', found backend {cfg.backend!r}")
    if cfg.perception_dtype not in PERCEPTION_DTYPES:
        raise BadArgumentError(f"perception_dtype: expected one of {list(PERCEPTION_DTYPES)}, "
                               f"found {cfg.perception_dtype!r}")
    if isinstance(cfg.confidence, bool) or not isinstance(cfg.confidence, (int, float)) or not 0 < cfg.confidence < 1:
        raise BadArgumentError(f"confidence: expected a level between 0 and 1 (e.g. 0.95), found {cfg.confidence!r}")
    if cfg.trace_trials < 0:
        raise BadArgumentError(f"trace_trials: expected >= 0, found {cfg.trace_trials}")
    ft = cfg.figure_trials
    if isinstance(ft, (str, bytes)) or not isinstance(ft, (tuple, list)) or not all(
            isinstance(t, int) and not isinstance(t, bool) and 0 <= t < cfg.trials for t in ft):
        raise BadArgumentError(f"figure_trials: expected a list of trial numbers in 0..{cfg.trials - 1} "
                               f"(trials {cfg.trials}), found {ft!r}")
    cfg = dataclasses.replace(cfg, figure_trials=tuple(sorted(set(ft))))
    if cfg.planner is not None:
        from agrnav.planning.planner import limits_bad

        bad = limits_bad(cfg.planner)
        if bad:  # every trial would end as a planner failure: say so before the first one
            raise BadArgumentError(f"planner.{bad}")
    for name, known in (("envs", world_names()), ("methods", method_names())):
        items = tuple(getattr(cfg, name))
        if not items:
            raise BadArgumentError(f"{name}: expected at least one of {known}, found none")
        unknown = [x for x in items if x not in known]
        if unknown:
            raise BadArgumentError(f"{name}: expected names from {known}, found unknown {unknown} (one of your own "
                                   f"comes in with --plugin FILE.py or MODULE)")
        dup = sorted({x for x in items if items.count(x) > 1})
        if dup:
            raise BadArgumentError(f"{name}: expected each name once, found duplicates {dup}")
    return cfg


def bench_config_from_args(config_file=None, fields: dict[str, str] | None = None, **values) -> BenchConfig:
    """BenchConfig from a YAML file (optional) overridden by the given, non-None top-level field values (the
    command line's `--trials 100`, `--envs a,b`, ...: BenchConfig field names; lists become tuples, and the
    switches `resume` / `keep_errors` count only when True) and by `fields`, {"episode.dt_s": "0.05",
    "planner.search.max_nodes": "50000", ...} (YAML texts); planner fields start from the simulator's planner
    (`sim_planner_config`'s base) when the YAML names none."""
    names = {f.name for f in dataclasses.fields(BenchConfig)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise BadArgumentError(f"bench_config_from_args: expected BenchConfig field names, found {unknown}")
    cfg = load_yaml(BenchConfig, config_file) if config_file else BenchConfig()
    changes: dict[str, Any] = {}
    for name, value in values.items():
        if value is None or (name in ("resume", "keep_errors") and value is False):
            continue
        changes[name] = tuple(value) if isinstance(value, list) else value
    if changes:
        cfg = dataclasses.replace(cfg, **changes)
    if fields:
        from agrnav.config import apply_fields
        from agrnav.sim.methods import planner_from_fields

        cfg = dataclasses.replace(cfg, episode=apply_fields(cfg.episode, fields, "episode"))
        planner = planner_from_fields(fields, cfg.planner)
        if planner is not None:
            cfg = dataclasses.replace(cfg, planner=planner)
    return validate(cfg)
