"""`agrnav plan`: map a world, plan start -> goal with one method, write plan.png and plan.json.

A runnable look at the planner (PythonRobotics style, without printing): the map is either the
full voxelised world or, with `observed_only`, what a few depth frames taken at the start show
(log-odds fusion, docs/facts.md section 4: each pose is integrated `frames_per_pose` times so that
surfaces reach the occupied threshold, about 6 hits). Planning is receding-horizon: plan, follow
the trajectory for `replan_period_s` (1 s, the parents' replanning rate), plan again from the
trajectory's state, until the goal is within 0.5 m or a step limit. The map stays fixed (no
closed-loop simulation). Methods: 'agrnav' (accumulated air cost, curvature, semantic speed),
'zhang' (TABV: the parent's frontier-only flight penalty, no speed compensation or curvature term),
'fan' (the Fan et al. 2019 baseline).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.paper import FLY_POWER_W, GROUND_POWER_W, GROUND_Z_M, HOVER_POWER_W, HOVER_SPEED_MPS
from agrnav.planning.fan import FanConfig, FanPlanner
from agrnav.planning.kinodynamic import SearchConfig
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.optimizer import OptimizerConfig
from agrnav.planning.planner import Planner, PlannerConfig
from agrnav.planning.state import State

METHODS = ("agrnav", "zhang", "fan")


def make_planner(method: str, time_budget_s: float = 1.0):
    """The planner of a method name (see the module docstring), with a per-call time budget."""
    if method == "agrnav":
        return Planner(PlannerConfig(time_budget_s=time_budget_s))
    if method == "zhang":
        return Planner(PlannerConfig(search=SearchConfig(parent_frontier_penalty=True),
                                     optimizer=OptimizerConfig(lambda_curvature=0.0),
                                     use_speed_compensation=False, time_budget_s=time_budget_s))
    if method == "fan":
        return FanPlanner(FanConfig(time_budget_s=time_budget_s))
    raise BadArgumentError(f"method: expected one of {list(METHODS)}, found {method!r}")


def _floor_classes(world, grid: GridSpec) -> np.ndarray:
    """uint8 [X, Y]: class of the floor under each cell centre (a ray straight down from 5 cm)."""
    xs, ys = grid.axis_centers_m(0), grid.axis_centers_m(1)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")
    o = np.stack([xx.ravel(), yy.ravel(), np.full(xx.size, 0.05)], axis=1)
    d = np.tile([0.0, 0.0, -1.0], (o.shape[0], 1))
    t, cls = world.raycast(o, d, 1.0)
    cls = np.where(np.isfinite(t), cls, 255).astype(np.uint8)
    return cls.reshape(xx.shape)


def build_map(world, voxel_m: float = 0.1, observed_only: bool = False, frames_per_pose: int = 6,
              stride_px: int = 4) -> tuple[PlanningMap, dict]:
    """The PlanningMap of a world (full voxelisation, or depth frames taken at the start)."""
    grid = GridSpec.from_bounds(world.bounds_min_m, world.bounds_max_m, voxel_m)
    info: dict = {"observed_only": observed_only, "voxel_m": voxel_m}
    if not observed_only:
        occupied, _classes = world.voxelize(grid)
        ground_class = _floor_classes(world, grid)
    else:
        from agrnav.mapping.occupancy import OccupancyMap
        from agrnav.world.camera import CameraConfig, CameraPose, DepthCamera

        om = OccupancyMap(grid)
        cam = DepthCamera(CameraConfig(stride_px=stride_px))
        s, g = np.asarray(world.start_m, dtype=float), np.asarray(world.goal_m, dtype=float)
        yaw0 = math.atan2(g[1] - s[1], g[0] - s[0])
        poses = [CameraPose((s[0], s[1], 0.3), yaw0 + dy) for dy in (-math.pi / 3, 0.0, math.pi / 3)]
        points = 0
        for pose in poses:
            cap = cam.capture(world, pose)
            for _ in range(frames_per_pose):
                om.integrate(cap.points_m, cap.origin_m, cap.classes)
            points += int(cap.points_m.shape[0])
        occupied = om.occupied()
        ground_class = om.ground_class
        info.update(frames=len(poses) * frames_per_pose, points_per_pass=points)
    info["occupied_voxels"] = int(np.count_nonzero(occupied))
    return PlanningMap.from_occupancy(grid, occupied, voxel_m, ground_class=ground_class), info


def energy_of(t_s: np.ndarray, p_m: np.ndarray, hover_speed_mps: float = HOVER_SPEED_MPS) -> dict:
    """Energy (J) of a sampled trip under Table 2's powers: ground when z < 0.1 m, hover when airborne and
    slower than hover_speed_mps horizontally, fly otherwise."""
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(p_m, dtype=float)
    if t.size < 2:
        return {"energy_j": 0.0, "time_s": 0.0, "air_time_s": 0.0, "length_m": 0.0, "avg_power_w": 0.0}
    dt = np.diff(t)
    mid = 0.5 * (p[1:] + p[:-1])
    speed_xy = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1) / np.maximum(dt, 1e-12)
    air = mid[:, 2] >= GROUND_Z_M
    power = np.where(air, np.where(speed_xy < hover_speed_mps, HOVER_POWER_W, FLY_POWER_W), GROUND_POWER_W)
    energy = float(np.sum(power * dt))
    total = float(t[-1] - t[0])
    return {"energy_j": energy, "time_s": total, "air_time_s": float(np.sum(dt[air])),
            "length_m": float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))),
            "avg_power_w": energy / total if total > 0 else 0.0}


def receding_horizon(planner, start: State, goal_m, pmap: PlanningMap, replan_period_s: float = 1.0,
                     max_steps: int = 40, goal_radius_m: float = 0.5, sample_dt_s: float = 0.05) -> dict:
    """Plan / follow / replan until the goal is within goal_radius_m or max_steps plans: samples + statuses."""
    goal = np.asarray(goal_m, dtype=float)
    state = start
    ts, ps, vs = [np.zeros(1)], [np.asarray(start.p_m)[None]], [np.asarray(start.v_mps)[None]]
    t_offset = 0.0
    plans = []
    reached = False
    for _ in range(max_steps):
        res = planner.plan(state, goal, pmap)
        plans.append({"status": res.status.value, "message": res.message,
                      "timings_s": {k: float(v) for k, v in res.timings_s.items()}, "nodes": res.search_nodes})
        if not res.ok:
            break
        traj = res.trajectory
        end_p = traj.sample([traj.duration_s])[0][0]
        to_end = np.linalg.norm(end_p - goal) <= goal_radius_m
        t_run = traj.duration_s if (to_end and traj.duration_s <= replan_period_s * 1.5) else \
            min(replan_period_s, traj.duration_s)
        if t_run <= 0:
            reached = np.linalg.norm(np.asarray(state.p_m) - goal) <= goal_radius_m
            break
        n = max(2, int(math.ceil(t_run / sample_dt_s)) + 1)
        tt = np.linspace(0.0, t_run, n)
        p, v, _a = traj.sample(tt)
        ts.append(t_offset + tt[1:])
        ps.append(p[1:])
        vs.append(v[1:])
        t_offset += t_run
        state = traj.state_at(t_run)
        if np.linalg.norm(p[-1] - goal) <= goal_radius_m:
            reached = True
            break
    return {"t_s": np.concatenate(ts), "p_m": np.concatenate(ps), "v_mps": np.concatenate(vs),
            "plans": plans, "reached": bool(reached)}


def plan_world(world_name: str, seed: int = 0, method: str = "agrnav", observed_only: bool = False,
               out_dir: str | Path = "out/plan") -> dict:
    """Build the map, plan start -> goal receding-horizon, write plan.png + plan.json; returns the summary."""
    from agrnav.viz.plan_plot import plot_plan
    from agrnav.world.generators import make_world

    planner = make_planner(method)
    world = make_world(world_name, seed)
    pmap, info = build_map(world, observed_only=observed_only)
    start = State(np.asarray(world.start_m, dtype=float))
    run = receding_horizon(planner, start, np.asarray(world.goal_m, dtype=float), pmap)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"world": world_name, "seed": int(seed), "method": method, "map": info,
               "start_m": list(map(float, world.start_m)), "goal_m": list(map(float, world.goal_m)),
               "reached": run["reached"], "plans": len(run["plans"]),
               "last_status": run["plans"][-1]["status"] if run["plans"] else None,
               **energy_of(run["t_s"], run["p_m"])}
    ground = run["p_m"][:, 2] < 0.1
    doc = {**summary, "plan_calls": run["plans"],
           "samples": {"t_s": run["t_s"].tolist(), "p_m": run["p_m"].tolist(), "v_mps": run["v_mps"].tolist(),
                       "is_ground": ground.tolist()}}
    (out / "plan.json").write_text(json.dumps(doc))
    g = pmap.grid
    extent = (g.origin_m[0], float(g.max_m[0]), g.origin_m[1], float(g.max_m[1]))
    plot_plan(out / "plan.png", pmap.occupied_inflated.any(axis=2), extent, run["t_s"], run["p_m"],
              world.start_m, world.goal_m,
              title=f"{world_name} seed {seed} {method}: {'reached' if run['reached'] else 'not reached'}")
    summary["files"] = [str(out / "plan.json"), str(out / "plan.png")]
    return summary
