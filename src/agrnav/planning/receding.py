"""Receding-horizon planning on a fixed map: plan, follow the trajectory for one replanning period,
plan again from the trajectory's state (the parents' 1 s replanning rate), until the goal is reached.
Used by `agrnav plan` (agrnav.bench.plan_demo), the planning benchmarks and tests; the closed loop
with sensing is agrnav.sim.episode."""

from __future__ import annotations

import math

import numpy as np

from agrnav.planning.map_view import PlanningMap
from agrnav.planning.state import State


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
