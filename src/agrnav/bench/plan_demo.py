"""`agrnav plan`: map a world, plan start -> goal with one method's planner, write plan.png and plan.json.

A runnable look at the planner (PythonRobotics style, without printing): the map is either the
full voxelised world or, with `observed_only`, what a few depth frames taken at the start show
(log-odds fusion, docs/facts.md section 4: each pose is integrated `frames_per_pose` times so that
surfaces reach the occupied threshold, about 6 hits). Planning is receding-horizon: plan, follow
the trajectory for `replan_period_s` (1 s, the parents' replanning rate), plan again from the
trajectory's state (agrnav.planning.receding), until the goal is within 0.5 m or a step limit. The
map stays fixed (no closed-loop simulation). The method is any registered one (agrnav.sim.methods):
its planner is the benchmark's, built by the same factory, so the demo and the benchmark run one
planning stack; a method's network is not used here (the map is fixed). Energy by the simulator's
mode rule and powers (agrnav.sim.energy.trip_energy).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from agrnav.grid import GridSpec
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.receding import receding_horizon
from agrnav.planning.state import State
from agrnav.sim.energy import trip_energy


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
    # The simulator's inflation rule and body (EpisodeConfig): the same clearance as in every episode.
    from agrnav.sim.episode_config import EpisodeConfig

    cfg = EpisodeConfig()
    return PlanningMap.from_occupancy(grid, occupied, cfg.inflation_m, ground_class=ground_class,
                                      rise_m=cfg.body_rise_m, walls=cfg.map_walls), info


def plan_world(world_name: str, seed: int = 0, method: str = "agrnav", observed_only: bool = False,
               out_dir: str | Path = "out/plan") -> dict:
    """Build the map, plan start -> goal receding-horizon, write plan.png + plan.json; returns the summary."""
    from agrnav.sim.methods import make_method
    from agrnav.viz.plan_plot import plot_plan
    from agrnav.world.generators import make_world

    planner = make_method(method).planner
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
               **trip_energy(run["t_s"], run["p_m"])}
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
