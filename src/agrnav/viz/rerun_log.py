"""The 3D view of an episode: a Rerun recording (`.rrd`) of the world, the maps, the plans and the robot.

`log_episode(trace, world, path)` writes the recording of one episode's trace
(`agrnav.sim.episode.run_episode(..., record_trace=True)`; the arrays are described in
agrnav.sim.episode_state, `episode_trace` and `MapTrace`) to a file, headless: nothing is spawned or
served, open it with `rerun FILE.rrd`. `agrnav demo --rerun FILE.rrd` calls it. The pipeline it shows
is the one of README "Architecture" / docs/CONTRACTS.md: the world the camera sees, the observed map,
the network's predictions written into it, the ESDF the planner reads and the ground / air trajectory.

One time line, `sim_time` (the episode's simulated seconds). Entity paths (world frame, z up, metres):

- `world/bounds` (Boxes3D, wireframe; static): the world's box.
- `world/obstacles` (Boxes3D; static): the world's boxes, coloured and labelled by semantic class.
- `world/cylinders` (Cylinders3D; static): its vertical cylinders, coloured by class.
- `world/floor` (Boxes3D; static): its floor patches (z in [-0.2, 0]), coloured by class.
- `world/start`, `world/goal` (Points3D; static).
- `map/observed` (Boxes3D; every replan and the end): the observed occupied voxels of the map.
- `map/predicted` (Boxes3D; every replan and the end): the prediction layer, coloured by class (methods
  with a network only).
- `map/esdf` (Boxes3D, flat tiles; every replan): the ESDF's x-y slice at the planned start's layer where
  it is below its cap, dark red inside obstacles, red to yellow to blue towards the cap.
- `plan/trajectory` (LineStrips3D; every accepted plan): the trajectory, one strip per run of one mode,
  driving green, airborne orange (agrnav.viz.palette).
- `robot/position` (Points3D; every step): the body sphere (its centre, radius = the body radius),
  coloured by mode.
- `robot/path` (LineStrips3D; every `path_every_s` and the last step): the executed path so far, by mode.
- `plots/height_m`, `plots/mode` (Scalars; every step): the robot's height; its mode (0 ground, 1 hover,
  2 fly).
- `events` (TextLog): every accepted plan (fallbacks marked) and the outcome.

A trace without the map arrays (one saved before they existed) gives the recording without the `map/`
and `plan/` entities. rerun-sdk is the optional extra `viewer` (`pip install -c constraints.txt -e
".[viewer]"`); it is imported only inside these functions, and a missing one is an AgrnavError naming the
extra. Its building blocks (`new_recording`, `log_world`, `log_trace`) take an open RecordingStream,
so any caller can add an episode to a recording of its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agrnav.errors import AgrnavError, BadArgumentError, install_hint, is_real
from agrnav.viz.palette import AIR_RGB, GROUND_RGB, class_rgb, distance_rgba, mode_rgb

#: The optional extra that brings rerun-sdk.
EXTRA = "viewer"
#: The time line of every recording (simulated seconds).
TIMELINE = "sim_time"
#: Entities `log_world` writes (static).
WORLD_ENTITIES = ("world/bounds", "world/obstacles", "world/cylinders", "world/floor", "world/start", "world/goal")
#: Entities `log_trace` writes, those of the map and plan arrays only when the trace has them.
TRACE_ENTITIES = ("map/observed", "map/predicted", "map/esdf", "plan/trajectory", "robot/position", "robot/path",
                  "plots/height_m", "plots/mode", "events")
APPLICATION_ID = "agrnav"


def require_rerun():
    """The `rerun` module, or AgrnavError naming the extra that installs it."""
    try:
        import rerun as rr
    except ImportError as e:
        raise AgrnavError(f"the 3D view (--rerun): expected the rerun-sdk package (install the {EXTRA!r} extra: "
                          f"{install_hint(EXTRA)}), found it missing ({e})") from None
    return rr


def check_target(path) -> Path:
    """`path` as a Path, once rerun imports and the name ends in .rrd (AgrnavError / BadArgumentError
    otherwise): what a caller checks before a long episode."""
    require_rerun()
    out = Path(path)
    if out.suffix != ".rrd":
        raise BadArgumentError(f"--rerun: expected a file name ending in .rrd, found {str(path)!r}")
    if out.is_dir():
        raise BadArgumentError(f"--rerun: expected a file name, found the folder {str(path)!r}")
    return out


def _blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="/", name="episode", contents=["/world/**", "/map/**", "/plan/**", "/robot/**"]),
        rrb.Vertical(rrb.TimeSeriesView(origin="/plots", name="height and mode"),
                     rrb.TextLogView(origin="/events", name="events")),
        column_shares=[3, 1]))


def new_recording(path, recording_id: str | None = None):
    """A RecordingStream writing to the file `path` (its folder is made), with the z-up world frame and
    the default layout (3D view, height / mode plots, events). Nothing is spawned or served."""
    rr = require_rerun()
    out = check_target(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)  # the sim clock is the only time line: the same trace, the same file
    rec.set_log_tick_enabled(False)
    rec.save(out, default_blueprint=_blueprint())
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def _rgba(rgb: np.ndarray, alpha: int) -> np.ndarray:
    rgb = np.asarray(rgb, dtype=np.uint8).reshape(-1, 3)
    return np.concatenate([rgb, np.full((len(rgb), 1), alpha, dtype=np.uint8)], axis=1)


def log_world(rec, world) -> None:
    """The world's box, obstacles (by class), floor patches, start and goal, as static entities."""
    rr = require_rerun()
    from agrnav.datasets.labels import CLASS_NAMES
    from agrnav.world.primitives import Box, Cylinder

    lo, hi = np.asarray(world.bounds_min_m, dtype=float), np.asarray(world.bounds_max_m, dtype=float)
    rec.log("world/bounds", rr.Boxes3D(mins=[lo], sizes=[hi - lo], colors=[(150, 150, 150)],
                                       fill_mode=rr.components.FillMode.MajorWireframe), static=True)
    boxes = [p for p in world.obstacles if isinstance(p, Box)]
    if boxes:
        mins = np.array([b.min_m for b in boxes], dtype=float)
        sizes = np.array([b.max_m for b in boxes], dtype=float) - mins
        cls = np.array([b.cls for b in boxes])
        rec.log("world/obstacles", rr.Boxes3D(mins=mins, sizes=sizes, colors=_rgba(class_rgb(cls), 150),
                                              labels=[CLASS_NAMES[c] for c in cls], show_labels=False,
                                              fill_mode=rr.components.FillMode.Solid), static=True)
    cyl = [p for p in world.obstacles if isinstance(p, Cylinder)]
    if cyl:
        cls = np.array([c.cls for c in cyl])
        rec.log("world/cylinders", rr.Cylinders3D(
            lengths=[c.height_m for c in cyl], radii=[c.radius_m for c in cyl],
            centers=[(*c.center_xy_m, 0.5 * (c.z_min_m + c.z_max_m)) for c in cyl],
            colors=_rgba(class_rgb(cls), 150), labels=[CLASS_NAMES[c] for c in cls], show_labels=False,
            fill_mode=rr.components.FillMode.Solid), static=True)
    floors = list(world.floors)
    if floors:
        from agrnav.world.primitives import GROUND_THICKNESS_M

        mins = np.array([(*f.min_xy_m, -GROUND_THICKNESS_M) for f in floors], dtype=float)
        maxs = np.array([(*f.max_xy_m, 0.0) for f in floors], dtype=float)
        rec.log("world/floor", rr.Boxes3D(mins=mins, sizes=maxs - mins,
                                          colors=_rgba(class_rgb([f.cls for f in floors]), 90),
                                          fill_mode=rr.components.FillMode.Solid), static=True)
    rec.log("world/start", rr.Points3D([world.start_m], radii=0.25, colors=[(20, 20, 20)], labels=["start"]),
            static=True)
    rec.log("world/goal", rr.Points3D([world.goal_m], radii=0.25, colors=[(230, 200, 0)], labels=["goal"]),
            static=True)


def _voxel_boxes(rr, flat_idx: np.ndarray, shape, origin: np.ndarray, voxel_m: float, colors: np.ndarray):
    ijk = np.stack(np.unravel_index(flat_idx, shape), axis=1)
    centers = origin + (ijk + 0.5) * voxel_m
    half = np.full((len(centers), 3), 0.5 * voxel_m)
    return rr.Boxes3D(centers=centers, half_sizes=half, colors=colors, fill_mode=rr.components.FillMode.Solid)


def _mode_strips(p: np.ndarray, mode: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """Split a path into strips of one colour class (driving / airborne); consecutive strips share their
    end point, so the line stays unbroken. Returns (strips, uint8 [S, 3] colours)."""
    air = np.asarray(mode).reshape(-1) != 0
    if len(p) < 2:
        return [], np.zeros((0, 3), dtype=np.uint8)
    cuts = np.flatnonzero(air[1:] != air[:-1]) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(p) - 1]])
    strips = [p[a:b + 1] for a, b in zip(starts, ends)]
    colours = np.where(air[starts][:, None], AIR_RGB[None], GROUND_RGB[None]).astype(np.uint8)
    return strips, colours


def _has(trace, *names: str) -> bool:
    return all(n in trace for n in names)


def log_trace(rec, trace: dict, path_every_s: float = 0.25) -> dict[str, int]:
    """Log an episode's trace on the `sim_time` line; returns how many rows went to each entity."""
    rr = require_rerun()
    from agrnav.mapping.snapshots import has_log, replay

    if not (is_real(path_every_s) and path_every_s > 0):
        raise BadArgumentError(f"path_every_s: expected a number > 0, found {path_every_s!r}")
    for name in ("t_s", "p_m", "mode"):
        if name not in trace:
            raise BadArgumentError(f"trace: expected the array {name!r} (run_episode(..., record_trace=True)), "
                                   f"found only {sorted(trace)}")
    t = np.asarray(trace["t_s"], dtype=float).reshape(-1)
    p = np.asarray(trace["p_m"], dtype=float).reshape(-1, 3)
    mode = np.asarray(trace["mode"]).reshape(-1)
    if not len(t) == len(p) == len(mode):
        raise BadArgumentError(f"trace: expected t_s, p_m, mode of one length, found {len(t)}, {len(p)}, {len(mode)}")
    counts: dict[str, int] = {}
    origin = np.asarray(trace.get("grid_origin_m", np.zeros(3)), dtype=float)
    voxel = float(np.asarray(trace.get("grid_voxel_m", 0.1)))

    # the maps, as the planner saw them at each replan
    for prefix, entity in (("obs_", "map/observed"), ("pred_", "map/predicted")):
        if not has_log(trace, prefix):
            continue
        shape = tuple(int(s) for s in np.asarray(trace[f"{prefix}shape"]))
        n = 0
        for ts, grid in replay(trace, prefix):
            flat = np.flatnonzero(grid.reshape(-1))
            vals = grid.reshape(-1)[flat]
            colours = (_rgba(np.full((len(flat), 3), 95, dtype=np.uint8), 230) if prefix == "obs_"
                       else _rgba(class_rgb(vals), 170))
            rec.set_time(TIMELINE, duration=ts)
            rec.log(entity, _voxel_boxes(rr, flat, shape, origin, voxel, colours))
            n += 1
        counts[entity] = n
    if _has(trace, "esdf_t_s", "esdf_z_m", "esdf_xy"):
        slices = np.asarray(trace["esdf_xy"], dtype=np.float32)
        cap = float(np.max(np.abs(slices))) if slices.size else 1.0
        for ts, z, d in zip(np.asarray(trace["esdf_t_s"]), np.asarray(trace["esdf_z_m"]), slices):
            # flat tiles where the distance is below its cap (farther cells are not drawn): one per map column
            ij = np.argwhere(d < cap - 1e-3)
            centers = np.column_stack([origin[:2] + (ij + 0.5) * voxel, np.full(len(ij), float(z))])
            half = np.tile([0.5 * voxel, 0.5 * voxel, 0.005], (len(ij), 1))
            rec.set_time(TIMELINE, duration=float(ts))
            rec.log("map/esdf", rr.Boxes3D(centers=centers, half_sizes=half,
                                           colors=distance_rgba(d[tuple(ij.T)], max(cap, voxel)),
                                           fill_mode=rr.components.FillMode.Solid))
        counts["map/esdf"] = len(slices)
    # the plans
    if _has(trace, "plan_t_s", "plan_start", "plan_p_m", "plan_mode"):
        starts = np.asarray(trace["plan_start"], dtype=np.int64)
        pp = np.asarray(trace["plan_p_m"], dtype=float).reshape(-1, 3)
        pm = np.asarray(trace["plan_mode"]).reshape(-1)
        fb = np.asarray(trace.get("plan_fallback", np.zeros(len(starts) - 1, bool)), dtype=bool)
        for j, ts in enumerate(np.asarray(trace["plan_t_s"], dtype=float)):
            seg = slice(starts[j], starts[j + 1])
            strips, colours = _mode_strips(pp[seg], pm[seg])
            rec.set_time(TIMELINE, duration=float(ts))
            rec.log("plan/trajectory", rr.LineStrips3D(strips, colors=colours, radii=0.04))
            length = float(np.sum(np.linalg.norm(np.diff(pp[seg], axis=0), axis=1)))
            note = " (fallback: planned on the observed map alone)" if fb[j] else ""
            rec.log("events", rr.TextLog(f"t = {ts:.2f} s: new plan, {length:.1f} m{note}", level="INFO"))
        counts["plan/trajectory"] = len(starts) - 1
    # the robot, every step
    radius = float(np.asarray(trace.get("robot_radius_m", 0.3)))
    body = p + np.array([0.0, 0.0, radius])
    if len(t):
        cols = _rgba(mode_rgb(mode), 255)
        rec.send_columns("robot/position", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Points3D.columns(positions=body, colors=cols,
                                                     radii=np.full(len(t), radius, dtype=np.float32)))
        rec.send_columns("plots/height_m", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Scalars.columns(scalars=p[:, 2]))
        rec.send_columns("plots/mode", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Scalars.columns(scalars=mode.astype(float)))
    counts["robot/position"] = counts["plots/height_m"] = counts["plots/mode"] = len(t)
    # the executed path so far, every path_every_s and at the last step
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    every = max(1, int(round(path_every_s / dt)))
    marks = sorted(set(range(1, len(t), every)) | ({len(t) - 1} if len(t) > 1 else set()))
    for i in marks:
        strips, colours = _mode_strips(p[:i + 1], mode[:i + 1])
        rec.set_time(TIMELINE, duration=float(t[i]))
        rec.log("robot/path", rr.LineStrips3D(strips, colors=colours, radii=0.05))
    counts["robot/path"] = len(marks)
    n_events = counts.get("plan/trajectory", 0)
    if len(t):
        rec.set_time(TIMELINE, duration=float(t[-1]))
        outcome = str(np.asarray(trace.get("outcome", "")))
        rec.log("events", rr.TextLog(f"t = {t[-1]:.2f} s: episode over, {outcome}",
                                     level="INFO" if outcome == "success" else "WARN"))
        n_events += 1
    counts["events"] = n_events
    return counts


class RecordingSink:
    """A Rerun recording written while a recording is replayed (`agrnav replay --rerun FILE.rrd`): the entities of
    an episode's recording that a replay has, on the same `sim_time` line (seconds since the first fused frame):
    `robot/position` at every fused frame and `robot/path` every `path_every_s`; at every plan call `map/observed`,
    `map/predicted` (by class), `plan/trajectory` (by mode) and an `events` line with the plan's status; the goal as
    `world/goal`. There is no `world/obstacles`: a recording has no ground truth."""

    def __init__(self, path, grid, goal_m, robot_radius_m: float = 0.3, path_every_s: float = 0.25) -> None:
        self.rr = require_rerun()
        self.path = check_target(path)
        self.rec = new_recording(self.path)
        self.grid, self.radius, self.path_every_s = grid, float(robot_radius_m), float(path_every_s)
        self.origin = np.asarray(grid.origin_m, dtype=float)
        self.rec.log("world/goal", self.rr.Points3D([np.asarray(goal_m, dtype=float)], radii=0.25,
                                                    colors=[(230, 200, 0)], labels=["goal"]), static=True)
        self._path: list[np.ndarray] = []
        self._last_path_t: float | None = None
        self.counts = dict.fromkeys(("robot/position", "robot/path", "map/observed", "map/predicted",
                                     "plan/trajectory", "events"), 0)

    def pose(self, t_s: float, position_m) -> None:
        rr, p = self.rr, np.asarray(position_m, dtype=float).reshape(3)
        self.rec.set_time(TIMELINE, duration=float(t_s))
        self.rec.log("robot/position", rr.Points3D([p + np.array([0.0, 0.0, self.radius])], radii=self.radius,
                                                   colors=[(40, 40, 40)]))
        self.counts["robot/position"] += 1
        self._path.append(p)
        if len(self._path) > 1 and (self._last_path_t is None or t_s - self._last_path_t >= self.path_every_s):
            self.rec.log("robot/path", rr.LineStrips3D([np.array(self._path)], colors=[(60, 60, 60)], radii=0.05))
            self.counts["robot/path"] += 1
            self._last_path_t = float(t_s)

    def maps(self, t_s: float, occupied, predicted, predicted_classes) -> None:
        """The observed occupied voxels and the predicted ones (bool / uint8 grids of the map)."""
        rr, shape, voxel = self.rr, self.grid.shape, self.grid.voxel_m
        self.rec.set_time(TIMELINE, duration=float(t_s))
        flat = np.flatnonzero(np.asarray(occupied, dtype=bool).reshape(-1))
        self.rec.log("map/observed", _voxel_boxes(rr, flat, shape, self.origin, voxel,
                                                  _rgba(np.full((len(flat), 3), 95, dtype=np.uint8), 230)))
        flat = np.flatnonzero(np.asarray(predicted, dtype=bool).reshape(-1))
        cls = np.asarray(predicted_classes).reshape(-1)[flat]
        self.rec.log("map/predicted", _voxel_boxes(rr, flat, shape, self.origin, voxel, _rgba(class_rgb(cls), 170)))
        self.counts["map/observed"] += 1
        self.counts["map/predicted"] += 1

    def plan(self, t_s: float, samples_m, on_ground, status: str, fallback: bool) -> None:
        """A plan call: the trajectory (positions [N, 3], on-ground flags [N]; empty when it failed), its status."""
        rr = self.rr
        self.rec.set_time(TIMELINE, duration=float(t_s))
        pts = np.asarray(samples_m, dtype=float).reshape(-1, 3)
        if len(pts) > 1:
            strips, colours = _mode_strips(pts, (~np.asarray(on_ground, dtype=bool)).astype(np.uint8))
            self.rec.log("plan/trajectory", rr.LineStrips3D(strips, colors=colours, radii=0.04))
            self.counts["plan/trajectory"] += 1
        note = " (fallback: planned on the observed map alone)" if fallback else ""
        self.rec.log("events", rr.TextLog(f"t = {t_s:.2f} s: plan {status}{note}",
                                          level="INFO" if status == "OK" else "WARN"))
        self.counts["events"] += 1

    def close(self) -> None:
        try:
            self.rec.flush()
        finally:
            self.rec.disconnect()


def log_episode(trace: dict, world, path, path_every_s: float = 0.25) -> Path:
    """Write the recording of one episode (`world` and its `trace`) to `path` (.rrd); returns the path.
    The entities are in the module docstring."""
    rec = new_recording(path)
    try:
        log_world(rec, world)
        log_trace(rec, trace, path_every_s=path_every_s)
        rec.flush()
    finally:
        rec.disconnect()
    return Path(path)
