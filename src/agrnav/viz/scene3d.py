"""A still 3D picture of an episode at one moment, drawn with matplotlib (mplot3d, Agg backend).

`scene_at(trace, t_s)` picks from an episode's trace (`run_episode(..., record_trace=True)`; the map and
plan arrays of agrnav.sim.episode_state `MapTrace`) what the Rerun recording (agrnav.viz.rerun_log) shows
at sim time `t_s`: the latest map snapshot, ESDF slice and plan at or before it, the path driven so far
and the robot's position. `plot_scene_3d` draws that with the world's obstacles, in the recording's
colours (agrnav.viz.palette): it is matplotlib's rendering of what the `.rrd` holds, for places where the
Rerun viewer cannot run (no display, no GPU: the README's picture, `benchmarks/make_3d_figure.py`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.viz.palette import class_rgb, distance_rgba, mode_rgb


def _latest(times, t_s: float) -> int | None:
    """Index of the last time <= t_s (None when all are later or there are none)."""
    times = np.asarray(times, dtype=float).reshape(-1)
    k = int(np.searchsorted(times, t_s + 1e-9, side="right")) - 1
    return k if k >= 0 else None


def scene_at(trace: dict, t_s: float) -> dict:
    """What the recording shows at `t_s` (s of sim time), as arrays:

    `observed_ijk` int [N, 3] and `predicted_ijk` [M, 3] with `predicted_cls` uint8 [M] (map voxels of the
    latest snapshot; empty without one), `esdf` float32 [X, Y] or None with `esdf_z_m`, `plan_p_m` [P, 3]
    and `plan_mode` [P] (the latest plan, or empty), `path_p_m` [S, 3] / `path_mode` [S] (the steps up to
    t_s) and `robot_m` [3] (the last of them, or the start)."""
    from agrnav.mapping.snapshots import has_log, replay

    t = np.asarray(trace["t_s"], dtype=float).reshape(-1)
    if not np.isfinite(t_s):
        raise BadArgumentError(f"t_s: expected a finite time, found {t_s}")
    out: dict = {"t_s": float(t_s)}
    for prefix, name in (("obs_", "observed"), ("pred_", "predicted")):
        ijk, cls = np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.uint8)
        if has_log(trace, prefix):
            k = _latest(trace[f"{prefix}t_s"], t_s)
            if k is not None:
                for j, (_, grid) in enumerate(replay(trace, prefix)):
                    if j == k:
                        flat = np.flatnonzero(grid.reshape(-1))
                        ijk = np.stack(np.unravel_index(flat, grid.shape), axis=1)
                        cls = grid.reshape(-1)[flat].copy()
                        break
        out[f"{name}_ijk"] = ijk
        if name == "predicted":
            out["predicted_cls"] = cls
    out["esdf"], out["esdf_z_m"] = None, None
    if "esdf_t_s" in trace:
        k = _latest(trace["esdf_t_s"], t_s)
        if k is not None:
            out["esdf"] = np.asarray(trace["esdf_xy"][k], dtype=np.float32)
            out["esdf_z_m"] = float(trace["esdf_z_m"][k])
    out["plan_p_m"], out["plan_mode"] = np.zeros((0, 3)), np.zeros(0, dtype=np.uint8)
    if "plan_t_s" in trace:
        k = _latest(trace["plan_t_s"], t_s)
        if k is not None:
            a, b = np.asarray(trace["plan_start"])[k:k + 2]
            out["plan_p_m"] = np.asarray(trace["plan_p_m"][a:b], dtype=float)
            out["plan_mode"] = np.asarray(trace["plan_mode"][a:b])
    n = int(np.searchsorted(t, t_s + 1e-9, side="right"))
    p = np.asarray(trace["p_m"], dtype=float).reshape(-1, 3)
    out["path_p_m"], out["path_mode"] = p[:n], np.asarray(trace["mode"])[:n]
    out["robot_m"] = p[n - 1] if n else np.asarray(trace.get("start_m", p[0] if len(p) else np.zeros(3)), float)
    return out


def _box_faces(lo, hi) -> list[np.ndarray]:
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    c = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    return [c[[0, 1, 2, 3]], c[[4, 5, 6, 7]], c[[0, 1, 5, 4]], c[[2, 3, 7, 6]], c[[1, 2, 6, 5]], c[[3, 0, 4, 7]]]


def _cylinder_faces(cx, cy, r, z0, z1, sides: int = 12) -> list[np.ndarray]:
    a = np.linspace(0, 2 * np.pi, sides + 1)
    ring = np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)
    faces = [np.array([[*ring[i], z0], [*ring[i + 1], z0], [*ring[i + 1], z1], [*ring[i], z1]])
             for i in range(sides)]
    faces.append(np.column_stack([ring, np.full(len(ring), z1)]))
    return faces


def _mode_lines(ax, p, mode, **kw) -> None:
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    if len(p) < 2:
        return
    segs = np.stack([p[:-1], p[1:]], axis=1)
    cols = mode_rgb(np.asarray(mode)[1:]) / 255.0
    ax.add_collection3d(Line3DCollection(segs, colors=cols, **kw))


def plot_scene_3d(world, trace: dict, path, t_s: float | None = None, title: str = "",
                  elev_deg: float = 42.0, azim_deg: float = -62.0, dpi: int = 110) -> Path:
    """Write a PNG of the episode at `t_s` (default: its end) seen from (elev_deg, azim_deg); returns it."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from agrnav.world.primitives import Box, Cylinder

    t_end = float(np.asarray(trace["t_s"])[-1]) if len(trace["t_s"]) else 0.0
    s = scene_at(trace, t_end if t_s is None else float(t_s))
    lo = np.asarray(world.bounds_min_m, dtype=float)
    hi = np.asarray(world.bounds_max_m, dtype=float)
    top = min(hi[2], 3.5)
    fig = plt.figure(figsize=(11, 8.5))
    ax = fig.add_subplot(projection="3d")
    faces, colours = [], []
    for p in world.obstacles:
        if isinstance(p, Box):
            lo_b, hi_b = np.maximum(p.min_m, lo), np.minimum(p.max_m, [hi[0], hi[1], top])
            f = _box_faces(lo_b, hi_b)
        elif isinstance(p, Cylinder):
            f = _cylinder_faces(*p.center_xy_m, p.radius_m, max(p.z_min_m, 0.0), min(p.z_max_m, top))
        else:
            continue
        faces += f
        colours += [class_rgb([p.cls])[0] / 255.0] * len(f)
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, facecolors=[(*c, 0.12) for c in colours],
                                             edgecolors=[(*c, 0.4) for c in colours], linewidths=0.3))
    org = np.asarray(trace.get("grid_origin_m", lo), dtype=float)
    voxel = float(np.asarray(trace.get("grid_voxel_m", 0.1)))
    if s["esdf"] is not None:
        step = max(1, int(np.ceil(max(s["esdf"].shape) / 120)))  # at most ~120 cells a side
        d = s["esdf"][::step, ::step]
        xs = org[0] + (np.arange(d.shape[0] + 1) * step) * voxel
        ys = org[1] + (np.arange(d.shape[1] + 1) * step) * voxel
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        cap = float(np.max(np.abs(s["esdf"]))) or 1.0
        rgba = distance_rgba(d, cap, alpha=110) / 255.0
        ax.plot_surface(gx, gy, np.full(gx.shape, s["esdf_z_m"]), facecolors=rgba, shade=False, linewidth=0,
                        antialiased=False, rstride=1, cstride=1)
    if len(s["observed_ijk"]):
        c = org + (s["observed_ijk"] + 0.5) * voxel
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], s=5.0, marker="s", c=[(0.25, 0.25, 0.25)], alpha=0.8, depthshade=False,
                   linewidths=0)
    if len(s["predicted_ijk"]):
        c = org + (s["predicted_ijk"] + 0.5) * voxel
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], s=5.0, marker="s", c=class_rgb(s["predicted_cls"]) / 255.0,
                   alpha=0.7, depthshade=False, linewidths=0)
    _mode_lines(ax, s["plan_p_m"], s["plan_mode"], linewidths=1.6, linestyles="dashed")
    _mode_lines(ax, s["path_p_m"], s["path_mode"], linewidths=3.0)
    r = float(np.asarray(trace.get("robot_radius_m", 0.3)))
    rb = s["robot_m"] + np.array([0.0, 0.0, r])
    ax.scatter(*rb, s=160, c="k", depthshade=False)
    ax.scatter(*np.asarray(world.start_m), s=60, marker="^", c="k", depthshade=False)
    ax.scatter(*np.asarray(world.goal_m), s=120, marker="*", c=[(0.9, 0.75, 0.0)], edgecolors="k",
               depthshade=False)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(0.0, top)
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], top))
    ax.view_init(elev=elev_deg, azim=azim_deg)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(handles=[Line2D([], [], color=np.asarray(mode_rgb([0])[0]) / 255, lw=3, label="driven: driving"),
                       Line2D([], [], color=np.asarray(mode_rgb([2])[0]) / 255, lw=3, label="driven: flying"),
                       Line2D([], [], color="grey", lw=1.6, ls="--", label="current plan (by mode)"),
                       Line2D([], [], color=(0.3, 0.3, 0.3), marker="s", ls="", label="observed voxels"),
                       Line2D([], [], color=class_rgb([13])[0] / 255, marker="s", ls="",
                              label="predicted voxels (by class)"),
                       Line2D([], [], color=(0.98, 0.55, 0.12), lw=6, alpha=0.5,
                              label=f"ESDF slice at z = {s['esdf_z_m'] or 0:.2f} m")],
              loc="upper left", fontsize=8)
    ax.set_title(title or f"t = {s['t_s']:.2f} s")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
