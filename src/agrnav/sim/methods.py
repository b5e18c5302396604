"""The navigation methods of the AGRNav paper's Table 1, as a registry (docs/CONTRACTS.md, "Conventions").

A method is the triple the paper varies: (perception, map update rule, planner).

| name | perception | update rule | planner | paper reference |
|---|---|---|---|---|
| fan    | none | none (observed map) | Fan et al. 2019 (grid A* + motion primitives) | Table 1, "Fan et al." |
| zhang  | none | none (observed map) | TABV as published (1) | Table 1, "Zhang et al." |
| opnet  | OPNet-style dense 3D CNN (occupancy) | merge (every voxel) | ours (2), no speed comp. | Table 1, "OPNet" |
| agrnav_nopred | none | none (observed map) | our planner with speed compensation (observed semantics) | ablation |
| agrnav | SCONet, semantic | query-based | our planner with speed compensation | Table 1, "AGRNav" |
| agrnav_nosc | SCONet, semantic | query-based | our planner, no speed compensation | ablation |
| oracle_window | the ground-truth window (a perfect network) | query-based | as agrnav | ceiling |
| oracle_world | the whole world, known from the start | (written once) | as agrnav | ceiling |
| agrnav_hits | SCONet's answer without its false positives (truth-corrected) | query-based | as agrnav | diagnostic |
| oracle_phantoms | the ground-truth window plus SCONet's false positives | query-based | as agrnav | diagnostic |

(1) kinodynamic search with the flying penalty on the frontier node only and the parents' 5 m horizon,
B-spline, no speed compensation, always the newest plan. (2) Our planner: the air cost accumulated over
the whole flight, a 10 m horizon, receding-horizon commitment.

`agrnav_nopred` is what prediction is measured against: `agrnav`, `agrnav_nosc` and the two
oracles differ from it only in what their perception adds to the map (and `agrnav_nosc` in the
speed compensation). The oracles (agrnav.sim.oracle) are the ceiling of every prediction method
and are not in the benchmark's default set, nor are the two diagnostics, which split a network's loss
against the ceiling into what its misses and what its false positives cost. Adding a method is one decorated factory:

    @register_method("mine")
    def _mine(checkpoints_dir=None, predictor=None, planner_config=None) -> Method:
        return Method("mine", planner=..., predictor=..., update_rule="query")

Networks are loaded from `<checkpoints_dir>/<name>/` (default: the package's shipped
checkpoints, agrnav/checkpoints/) once per `make_method` call, in `perception_dtype` ("auto": bf16
on a CPU with native bf16, else fp32; Predictor); tests inject a `predictor`.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.paper import PARENT_HORIZON_M
from agrnav.plugins import load_entry_points
from agrnav.registry import register

UpdateRule = Literal["none", "merge", "query"]

_REGISTRY: dict[str, Callable[..., Method]] = {}
_TAKES_DTYPE: dict[str, bool] = {}
#: "No wall-clock limit" for the planners in the simulator (node and evaluation budgets bound them).
_NO_LIMIT_S = 600.0


@dataclass
class Method:
    """A built method: planner (has `.plan(State, goal_m, PlanningMap)`), optional predictor, update rule."""

    name: str
    planner: Any
    predictor: Any = None
    update_rule: UpdateRule = "none"
    speed_compensation: bool = False

    def __post_init__(self) -> None:
        if self.update_rule not in ("none", "merge", "query"):
            raise BadArgumentError(
                f"Method.update_rule: expected 'none', 'merge' or 'query', found {self.update_rule!r}")
        if (self.predictor is None) != (self.update_rule == "none"):
            raise BadArgumentError(f"Method {self.name!r}: a predictor needs an update rule and vice versa, found "
                                   f"predictor={type(self.predictor).__name__}, update_rule={self.update_rule!r}")
        if not callable(getattr(self.planner, "plan", None)):
            raise BadArgumentError(f"Method.planner: expected an object with .plan(...), found {self.planner!r}")


def register_method(name: str):
    """Decorator: register `factory(checkpoints_dir=None, predictor=None, planner_config=None) -> Method`.

    A factory that loads a network may also take `perception_dtype="auto"` (the precision the
    benchmark asks for, passed to `load_predictor`); one without that parameter is never given it.
    """
    def deco(fn):
        params = inspect.signature(fn).parameters
        register(_REGISTRY, "method", name, fn)
        _TAKES_DTYPE[name] = "perception_dtype" in params or any(
            p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
        return fn
    return deco


def _register_entry_point(name: str, fn: Callable) -> None:
    """How an entry point of group `agrnav.methods` that names a callable is registered (agrnav.plugins)."""
    register_method(name)(fn)


def method_names() -> list[str]:
    """Registered method names, in registration order (the paper's order for the built-ins; then the entry
    points of group `agrnav.methods`, agrnav.plugins)."""
    load_entry_points("methods", _register_entry_point)
    return list(_REGISTRY)


def make_method(name: str, checkpoints_dir: str | Path | None = None, predictor: Any = None,
                planner_config: Any = None, perception_dtype: str = "auto") -> Method:
    """Build method `name`; `predictor` (an object with `.predict`) replaces the checkpoint when given."""
    load_entry_points("methods", _register_entry_point)
    if name not in _REGISTRY:
        raise BadArgumentError(f"method: expected one of {method_names()}, found {name!r}")
    extra = {"perception_dtype": perception_dtype} if _TAKES_DTYPE[name] else {}
    return _REGISTRY[name](checkpoints_dir=checkpoints_dir, predictor=predictor, planner_config=planner_config,
                           **extra)


def planner_config_for(name: str, planner_config: Any) -> Any:
    """The planner config that method `name` is built with from a run's `PlannerConfig`: the config itself for the
    methods on the kinodynamic planner, None (its own FanConfig defaults) for `fan`, whose planner is another one."""
    return None if name == "fan" else planner_config


def shipped_checkpoints_dir() -> Path:
    """The package's checkpoints folder (agrnav/checkpoints), holding sconet/ and opnet/."""
    import agrnav

    return Path(agrnav.__file__).resolve().parent / "checkpoints"


def load_predictor(model: str, checkpoints_dir: str | Path | None = None, dtype: str = "auto"):
    """Predictor of `<checkpoints_dir>/<model>/` (default the shipped one) in precision `dtype`
    (Predictor's choices; "auto" = bf16 on a CPU with native bf16, else fp32); a missing folder is named."""
    root = Path(checkpoints_dir) if checkpoints_dir is not None else shipped_checkpoints_dir()
    d = root / model
    if not (d / "model.safetensors").is_file():
        raise BadInputFileError(f"{d}: expected a checkpoint folder with model.safetensors and config.yaml, "
                                f"found {'no folder' if not d.is_dir() else sorted(p.name for p in d.iterdir())}")
    from agrnav.perception import Predictor

    return Predictor.from_checkpoint(d, expect_model=model, dtype=dtype)


def limit_threads(n: int = 1) -> int | None:
    """Set torch's intra-op threads to `n` if torch is loaded; returns the previous count (None if not loaded).

    Fixed thread counts make a network's float results independent of how trials are spread over
    workers (the benchmark's determinism contract).
    """
    torch = sys.modules.get("torch")
    if torch is None:
        return None
    prev = torch.get_num_threads()
    torch.set_num_threads(n)
    return prev


#: The search's air-time heuristic in the closed loop (SearchConfig.air_heuristic). "crossing", the
#: planner's default, saves energy when the map is known, but on the simulator's growing,
#: optimistic map (unknown = free) it makes the receding-horizon search drive along a wall towards
#: its unseen end and lose episodes, so the simulator keeps the plain heuristic unless a config
#: asks (docs/decisions.md, "Simulator air-time heuristic: none").
SIM_AIR_HEURISTIC = "none"


def sim_planner_base():
    """The PlannerConfig the simulator starts from: the planner's defaults with SIM_AIR_HEURISTIC."""
    from agrnav.config import replace
    from agrnav.planning.planner import PlannerConfig

    default = PlannerConfig()
    return replace(default, search=replace(default.search, air_heuristic=SIM_AIR_HEURISTIC))


def planner_from_fields(fields: dict[str, str], base=None):
    """The PlannerConfig that `--planner.*` flags give (`fields` as `config.field_flag_values` returns them) over
    `base` (default the simulator's, `sim_planner_base`); None when no planner flag is given, which means the
    simulator's own (`sim_planner_config`). `agrnav bench`, `agrnav data loop` and `agrnav replay` read them so."""
    if not any(k.startswith("planner.") for k in fields):
        return None
    from agrnav.config import apply_fields

    return apply_fields(base if base is not None else sim_planner_base(), fields, "planner")


def sim_planner_config(speed_compensation: bool, planner_config=None):
    """The planner config the simulator uses: budgets in nodes and evaluations, no wall-clock limits.

    The planners' defaults stop a search after 50 ms and NLopt after 5 ms of wall clock, so on a
    loaded machine the same world would give other trajectories; in the benchmark the node budget
    (100,000, agrnav.paper.PARENT_NODE_BUDGET) and the evaluation budget (300) bound the work instead,
    so a seed reproduces its rows on any load and worker count. The wall-clock time of each plan is
    still reported. Without a `planner_config` the search uses SIM_AIR_HEURISTIC.
    """
    from agrnav.config import replace

    cfg = planner_config if planner_config is not None else sim_planner_base()
    return replace(cfg, time_budget_s=_NO_LIMIT_S, use_speed_compensation=speed_compensation,
                   search=replace(cfg.search, time_budget_s=_NO_LIMIT_S),
                   optimizer=replace(cfg.optimizer, time_budget_s=0.0))


def _kinodynamic_planner(planner_config, speed_compensation: bool, parent_frontier_penalty: bool = False):
    from agrnav.config import replace
    from agrnav.planning.planner import Planner

    cfg = sim_planner_config(speed_compensation, planner_config)
    if parent_frontier_penalty:  # TABV as published (docs/facts.md, "Search"): its cost, its horizon, the newest plan
        cfg = replace(cfg, commit_margin=None, search=replace(cfg.search, parent_frontier_penalty=True,
                                                              horizon_m=PARENT_HORIZON_M))
    return Planner(cfg)


@register_method("fan")
def _fan(checkpoints_dir=None, predictor=None, planner_config=None) -> Method:
    from agrnav.config import replace
    from agrnav.planning.fan import FanConfig, FanPlanner

    cfg = planner_config if planner_config is not None else FanConfig()
    # wall-clock budget off for reproducible rows, as for the kinodynamic planner (see sim_planner_config)
    return Method("fan", planner=FanPlanner(replace(cfg, time_budget_s=_NO_LIMIT_S)))


@register_method("zhang")
def _zhang(checkpoints_dir=None, predictor=None, planner_config=None) -> Method:
    # TABV as published: the flying penalty counts at the frontier node only, no speed compensation
    return Method("zhang", planner=_kinodynamic_planner(planner_config, speed_compensation=False,
                                                        parent_frontier_penalty=True))


def _ours(name: str, planner_config, speed_compensation: bool, predictor=None, update_rule: UpdateRule = "none"
          ) -> Method:
    """A method on our planner (air time charged over the whole flight); only perception, the update
    rule and speed compensation vary between these rows."""
    return Method(name, planner=_kinodynamic_planner(planner_config, speed_compensation=speed_compensation),
                  predictor=predictor, update_rule=update_rule, speed_compensation=speed_compensation)


@register_method("opnet")
def _opnet(checkpoints_dir=None, predictor=None, planner_config=None, perception_dtype="auto") -> Method:
    pred = predictor if predictor is not None else load_predictor("opnet", checkpoints_dir, perception_dtype)
    return _ours("opnet", planner_config, False, pred, "merge")


@register_method("agrnav_nopred")
def _agrnav_nopred(checkpoints_dir=None, predictor=None, planner_config=None) -> Method:
    return _ours("agrnav_nopred", planner_config, True)


@register_method("agrnav")
def _agrnav(checkpoints_dir=None, predictor=None, planner_config=None, perception_dtype="auto") -> Method:
    pred = predictor if predictor is not None else load_predictor("sconet", checkpoints_dir, perception_dtype)
    return _ours("agrnav", planner_config, True, pred, "query")


@register_method("agrnav_nosc")
def _agrnav_nosc(checkpoints_dir=None, predictor=None, planner_config=None, perception_dtype="auto") -> Method:
    pred = predictor if predictor is not None else load_predictor("sconet", checkpoints_dir, perception_dtype)
    return _ours("agrnav_nosc", planner_config, False, pred, "query")


# The oracles: `predictor` replaces a checkpoint, and an oracle has none, so it is always the ground truth.
@register_method("oracle_window")
def _oracle_window(checkpoints_dir=None, predictor=None, planner_config=None) -> Method:
    from agrnav.sim.oracle import WindowOracle

    return _ours("oracle_window", planner_config, True, WindowOracle(), "query")


@register_method("oracle_world")
def _oracle_world(checkpoints_dir=None, predictor=None, planner_config=None) -> Method:
    from agrnav.sim.oracle import WorldOracle

    return _ours("oracle_world", planner_config, True, WorldOracle(), "query")


# Diagnostics: SCONet's answer corrected by the truth on one side only (agrnav.sim.oracle.TruthFiltered).
@register_method("agrnav_hits")
def _agrnav_hits(checkpoints_dir=None, predictor=None, planner_config=None, perception_dtype="auto") -> Method:
    from agrnav.sim.oracle import TruthFiltered

    pred = predictor if predictor is not None else load_predictor("sconet", checkpoints_dir, perception_dtype)
    return _ours("agrnav_hits", planner_config, True, TruthFiltered(pred, "hits"), "query")


@register_method("oracle_phantoms")
def _oracle_phantoms(checkpoints_dir=None, predictor=None, planner_config=None, perception_dtype="auto") -> Method:
    from agrnav.sim.oracle import TruthFiltered

    pred = predictor if predictor is not None else load_predictor("sconet", checkpoints_dir, perception_dtype)
    return _ours("oracle_phantoms", planner_config, True, TruthFiltered(pred, "phantoms"), "query")
