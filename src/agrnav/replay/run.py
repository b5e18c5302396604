"""`agrnav replay`: a recorded bag through the simulator's mapping, network and planner, frame by frame.

AGRNav paper, Fig. 2 and section III (mapping, scene completion in a robot-centred window, the
query-based update, the planner), on recorded data instead of the simulator's camera. Every stage is the
simulator's own function (one home each):
- fusion: each depth frame becomes the simulator's `Rays` (agrnav.replay.frames) and the map's points by
  `agrnav.sim.depth_fusion.frame_points`, fused into an `OccupancyMap` with `occupancy_config` of an
  `EpisodeConfig` whose camera period is the recording's frame period (the median interval between the
  used frames, by the recording's log time): one frame then carries that period's worth of the parents'
  30 Hz evidence, as a simulator frame does (agrnav.sim.episode_config);
- perception (methods with a network, every `perceive_every_s` of recording time, default the
  simulator's `perception_period_s`): `agrnav.sim.perception_step.episode_window` + `predict_views` on
  the window around the robot, written at once (no latency model: the recording's clock does not wait)
  by the method's update rule (`PredictionState.apply`);
- planning (every `plan_every_s`, default the simulator's `replan_period_s`):
  `agrnav.sim.planning_maps.planning_map` (and `fallback_planning_map` when the map with predictions
  admits no trajectory, `EpisodeConfig.prediction_fallback`) and the method's planner from the robot's
  pose and velocity at that frame to the goal (`agrnav.sim.episode.plan_once`). The robot does not follow
  the plans: the recording says where it went (open loop).
Schedules run on the recording's clock: the first used frame runs both, then the first frame at or after
each multiple of the period.

The output folder (docs/CONTRACTS.md, "Replay"): `summary.json`, `plans.jsonl`, `map.npz`,
`replay.mcap` (agrnav.replay.foxglove), `predictions/` (SemanticKITTI layout, `agrnav.datasets.semantic_kitti`)
and `provenance.json` (agrnav.provenance). A folder holding an earlier replay is refused unless
`overwrite` (docs/bad_inputs.md row 27); one writer per folder (agrnav.folder_lock).

This module is the loop and its output; the settings and their checks are in `agrnav.replay.settings`, what
is read from the recording before the loop in `agrnav.replay.inputs`.
"""

from __future__ import annotations

import json
import shutil
import time
import warnings
from pathlib import Path

import numpy as np

from agrnav.config import to_dict
from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.replay.frames import CameraMount, DepthRays, PixelCounts, PoseTrack, yaw_of
from agrnav.replay.inputs import _first_frame, _intrinsics, _map_grid, _poses, _stamp
from agrnav.replay.recording import IMAGE, POSE_TYPES, Intrinsics, Recording, decode_depth
from agrnav.replay.settings import CLOCKS, ReplaySettings, _check, _finite

#: What a replay writes into its folder (an earlier replay's are refused without `overwrite`).
OUTPUT_FILES = ("summary.json", "plans.jsonl", "map.npz", "replay.mcap", "predictions")
#: The sequence the per-call predictions are written under (predictions/sequences/00/...).
SEQUENCE = "00"
#: Spacing of the trajectory samples in plans.jsonl and on /agrnav/plan (s).
SAMPLE_DT_S = 0.1


def _out_folder(s: ReplaySettings) -> Path:
    out = Path(s.out_dir)
    if out.exists() and not out.is_dir():
        raise BadArgumentError(f"--out {out}: expected a folder, found a file")
    found = [n for n in OUTPUT_FILES if (out / n).exists()]
    if found and not s.overwrite:
        raise BadArgumentError(f"--out {out}: expected a new or empty folder, found an earlier replay's {found}; "
                               f"choose another --out or pass --overwrite")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadArgumentError(f"--out {out}: expected a writable folder, found {e.strerror or e}") from None
    return out


def replay(settings: ReplaySettings, predictor=None, progress=None) -> dict:
    """Replay `settings.bag` (see the module doc); returns the summary (also written to summary.json).

    `predictor` replaces the method's checkpoint (as `make_method`); `progress(frames_done, frames_total)`
    is called after each used frame. Bad settings and bad recordings raise AgrnavError subclasses naming the flag,
    file, topic or message, before the output folder is touched where they can be found up front.
    """
    from agrnav.config import replace
    from agrnav.sim.episode_config import EpisodeConfig
    from agrnav.sim.methods import make_method, planner_config_for

    s = settings
    _check(s)
    if s.rerun is not None:  # a bad target or a missing extra is said before the recording is read
        from agrnav.viz.rerun_log import check_target

        check_target(s.rerun)
    t_wall0 = time.perf_counter()
    base = s.episode if s.episode is not None else EpisodeConfig()
    mount = CameraMount(s.camera_offset_m if s.camera_offset_m is not None else (0.0, 0.0, base.camera_height_m),
                        _finite(s.camera_pitch_rad, "--camera-pitch"))
    with Recording(s.bag) as rec:
        rec.require(s.depth_topic, (IMAGE,), "--depth-topic")
        pose_type = rec.require(s.odom_topic, POSE_TYPES, "--odom-topic").msgtype
        intr = _intrinsics(rec, s)
        track, pose_frame = _poses(rec, s, pose_type)
        kept = rec.log_times(s.depth_topic, s.every, s.max_frames)
        _first_frame(rec, s, intr)
        period_s = float(np.median(np.diff(kept))) * 1e-9 if len(kept) > 1 else base.camera_period_s
        if not period_s > 0:
            raise BadInputFileError(f"{rec.path}: topic {s.depth_topic}: expected depth frames at distinct times, "
                                    f"found {len(kept)} frames with a median interval of {period_s} s")
        cfg = replace(base, camera_period_s=period_s,
                      replan_period_s=s.plan_every_s if s.plan_every_s is not None else base.replan_period_s,
                      perception_period_s=(s.perceive_every_s if s.perceive_every_s is not None
                                           else base.perception_period_s))
        grid = _map_grid(track, s, cfg, mount)
        goal = np.asarray(s.goal_m, dtype=float)
        if not bool(grid.contains_point(goal.reshape(1, 3))[0]):
            raise BadArgumentError(f"--goal X Y Z: expected a point inside the map, x in [{grid.origin[0]:.2f}, "
                                   f"{grid.max_m[0]:.2f}), y in [{grid.origin[1]:.2f}, {grid.max_m[1]:.2f}), z in "
                                   f"[{grid.origin[2]:.2f}, {grid.max_m[2]:.2f}) m, found {goal.tolist()}"
                                   + ("" if s.map_bounds_m is not None else
                                      " (the map covers the recorded poses and the sensor's range around them; "
                                      "--map-bounds XMIN YMIN XMAX YMAX sets it)"))
        method = make_method(s.method, checkpoints_dir=s.checkpoints_dir, predictor=predictor,
                             planner_config=planner_config_for(s.method, s.planner),
                             perception_dtype=s.perception_dtype)
        if getattr(method.predictor, "needs_world", False):
            raise BadArgumentError(f"--method {s.method}: expected a method that does not read the simulator's "
                                   f"ground truth (a recording has none), found one that does")
        out = _out_folder(s)
        from agrnav.folder_lock import FolderLock
        from agrnav.provenance import recorded_run

        with FolderLock(out / ".lock"):
            for name in OUTPUT_FILES:  # --overwrite: the earlier replay's files go first
                p = out / name
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
            with recorded_run(out, extra={"kind": "replay", "bag": str(rec.path), "method": s.method}):
                run = _Run(rec, s, cfg, grid, intr, track, mount, method, out, len(kept))
                summary = run.frames(progress)
                summary.update(recording={"path": str(rec.path), "kind": rec.kind, "storage": rec.storage,
                                          "topics": {t.name: {"type": t.msgtype, "messages": t.count}
                                                     for t in rec.topics.values()},
                                          "pose_frame_id": pose_frame, "pose_type": pose_type})
                summary["wall_s"]["total"] = time.perf_counter() - t_wall0
                (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


class _Run:
    """The frame loop of one replay and what it writes (see the module doc)."""

    def __init__(self, rec, s: ReplaySettings, cfg, grid, intr: Intrinsics, track: PoseTrack, mount: CameraMount,
                 method, out: Path, n_kept: int) -> None:
        from agrnav.mapping.occupancy import OccupancyMap
        from agrnav.replay.foxglove import ReplayMcap
        from agrnav.sim.episode_config import occupancy_config
        from agrnav.sim.planning_maps import PlanningMaps, PredictionState, with_local_box

        cfg = with_local_box(cfg, method.planner)  # the refreshed box follows the planner's horizon
        self.rec, self.s, self.cfg, self.grid, self.intr = rec, s, cfg, grid, intr
        self.track, self.mount, self.method, self.out, self.n_kept = track, mount, method, out, n_kept
        self.goal = np.asarray(s.goal_m, dtype=float)
        self.omap = OccupancyMap(grid, occupancy_config(cfg))
        self.prediction = (PredictionState(grid, method.update_rule, cfg.inflation_m + grid.voxel_m,
                                           cfg.observed_free_wins) if method.predictor is not None else None)
        self.maps = PlanningMaps(grid, cfg)
        self.maps_obs = None
        self.mcap = ReplayMcap(out / "replay.mcap")
        self.rerun = None
        if s.rerun is not None:
            from agrnav.viz.rerun_log import RecordingSink

            self.rerun = RecordingSink(s.rerun, grid, self.goal, cfg.robot.radius_m)
        self.rays_model: DepthRays | None = None
        self.pixels = PixelCounts()
        self.calls: list[dict] = []
        self.statuses: dict[str, int] = {}
        self.n_plans = self.n_fallback = 0
        self.wall = dict.fromkeys(("decode", "fusion", "perception", "update", "plan", "write"), 0.0)

    # ----- the loop --------------------------------------------------------------------------------------
    def frames(self, progress=None) -> dict:
        from agrnav.sim.depth_fusion import frame_points

        s, rec = self.s, self.rec
        counts = {"depth_messages": rec.topics[s.depth_topic].count, "skipped_by_every": 0, "used": 0,
                  "without_pose": 0, "fused": 0}
        pose_rules = {"exact": 0, "interpolated": 0, "nearest": 0}
        t_first = next_perc = next_plan = t_last = None
        perc_ns = int(round(self.cfg.perception_period_s * 1e9))
        plan_ns = int(round(self.cfg.replan_period_s * 1e9))
        with open(self.out / "plans.jsonl", "w", encoding="utf-8") as plans:
            try:
                for index, log_ns, msg in rec.messages(s.depth_topic):
                    if index % s.every:
                        counts["skipped_by_every"] += 1
                        continue
                    if counts["used"] >= self.n_kept:
                        break
                    counts["used"] += 1
                    t0 = time.perf_counter()
                    where = f"{rec.path}: topic {s.depth_topic}: message {index}"
                    t_ns = _stamp(msg, log_ns, s.clock, where)
                    image = decode_depth(msg, where)
                    pose = self.track.at(t_ns, s.pose_tolerance_s)
                    if pose is None:
                        counts["without_pose"] += 1
                        continue
                    if self.rays_model is None:
                        self.rays_model = DepthRays(self.intr, image.depth_m.shape, s.pixel_stride)
                    origin, rot = self.mount.camera_pose(pose)
                    rays, px = self.rays_model.rays(image.depth_m, origin, rot)
                    self.pixels = self.pixels + px
                    pts, cls, surface = frame_points(rays)
                    t1 = time.perf_counter()
                    self.omap.integrate(pts, origin, cls)
                    t2 = time.perf_counter()
                    self.wall["decode"] += t1 - t0
                    self.wall["fusion"] += t2 - t1
                    counts["fused"] += 1
                    pose_rules[pose.rule] += 1
                    t_first = t_ns if t_first is None else t_first
                    t_last = t_ns
                    self.mcap.pose(t_ns, pose.position_m, pose.quaternion_xyzw)
                    t_rel = (t_ns - t_first) * 1e-9
                    if self.rerun is not None:
                        self.rerun.pose(t_rel, pose.position_m)
                    if self.prediction is not None and (next_perc is None or t_ns >= next_perc):
                        self._perceive(index, t_ns, t_rel, pose, surface)
                        next_perc = _next_due(t_first, t_ns, perc_ns)
                    if next_plan is None or t_ns >= next_plan:
                        plans.write(json.dumps(self._plan(index, t_ns, t_rel, pose)) + "\n")
                        plans.flush()
                        next_plan = _next_due(t_first, t_ns, plan_ns)
                    if progress is not None:
                        progress(counts["used"], self.n_kept)
                if counts["fused"] == 0:
                    span = (self.track.t_ns[0] * 1e-9, self.track.t_ns[-1] * 1e-9)
                    raise BadInputFileError(
                        f"{rec.path}: topic {s.depth_topic}: expected at least one depth frame with a pose on "
                        f"{s.odom_topic} within --pose-tolerance-s {s.pose_tolerance_s} s, found none of "
                        f"{counts['used']} frames (poses span {span[0]:.3f} .. {span[1]:.3f} s, --clock {s.clock})")
                t0 = time.perf_counter()
                self.mcap.voxels(t_last, *self._voxel_centres())
                self.wall["write"] += time.perf_counter() - t0
            finally:
                self.mcap.close()
                if self.rerun is not None:
                    self.rerun.close()
        return self._finish(counts, pose_rules, t_first, t_last)

    # ----- perception --------------------------------------------------------------------------------
    def _perceive(self, index: int, t_ns: int, t_rel: float, pose, surface: np.ndarray) -> None:
        from agrnav.datasets.semantic_kitti import write_frame, write_prediction
        from agrnav.mapping.prediction_update import NO_CLASS
        from agrnav.sim.perception_step import episode_window, predict_views
        from agrnav.sim.planning_maps import prediction_expiry_frames

        t0 = time.perf_counter()
        views, views_at = episode_window(self.grid, self.omap, pose.position_m, self.cfg, surface, self.goal)
        wp = predict_views(self.method.predictor, views, views_at, self.grid, self.cfg, started_s=t_rel)
        t1 = time.perf_counter()
        self.prediction.apply(wp, self.omap, pose.position_m, prediction_expiry_frames(self.cfg))
        t2 = time.perf_counter()
        call = len(self.calls)
        root = self.out / "predictions"
        # predicted classes as raw ids; an occupancy-only network's voxels (class NO_CLASS) as class 1, as
        # `agrnav predict` writes them
        labels = np.where(wp.occupied, np.where(wp.classes == NO_CLASS, 1, wp.classes), 0).astype(np.uint8)
        write_prediction(root, SEQUENCE, call, labels)
        write_frame(root / "sequences" / SEQUENCE / "voxels", call, wp.input,
                    free=wp.free if wp.free is not None else views.free)
        self.calls.append({"call": call, "frame": index, "t_s": t_rel, "stamp_ns": t_ns,
                           "pose": _pose_dict(pose), "window": wp.window.to_dict(),
                           "input_occupied_voxels": int(np.count_nonzero(wp.input)),
                           "predicted_voxels": int(np.count_nonzero(wp.occupied)), "wall_s": wp.wall_s})
        self.wall["perception"] += t1 - t0
        self.wall["update"] += t2 - t1
        self.wall["write"] += time.perf_counter() - t2

    # ----- planning ----------------------------------------------------------------------------------
    def _plan(self, index: int, t_ns: int, t_rel: float, pose) -> dict:
        from agrnav.planning.planner import PlanStatus
        from agrnav.planning.state import State
        from agrnav.sim.episode import plan_once
        from agrnav.sim.planning_maps import fallback_planning_map, planning_map

        t0 = time.perf_counter()
        ok = PlanStatus.OK.name
        pmap, occ, observed, _ = planning_map(self.maps, self.omap, self.prediction, self.method.speed_compensation,
                                              pose.position_m)
        start = State(pose.position_m, pose.velocity_mps, np.zeros(3))
        res, status, crash = plan_once(self.method.planner, start, self.goal, pmap)
        first_status, fallback = status, False
        if status != ok and crash is None and self.prediction is not None and self.cfg.fallback_active:
            self.maps_obs, pmap_fb, _ = fallback_planning_map(self.maps_obs, self.grid, self.cfg, self.omap, occ,
                                                              observed, pose.position_m,
                                                              self.method.speed_compensation)
            res_fb, status_fb, crash_fb = plan_once(self.method.planner, start, self.goal, pmap_fb)
            if crash_fb is None and status_fb == ok and res_fb.trajectory is not None:
                res, status, fallback = res_fb, status_fb, True
        wall = time.perf_counter() - t0
        self.wall["plan"] += wall
        self.n_plans += 1
        self.n_fallback += int(fallback)
        self.statuses[status] = self.statuses.get(status, 0) + 1
        traj = res.trajectory if (res is not None and status == ok) else None
        samples = np.zeros((0, 3))
        row_traj = []
        duration = None
        if traj is not None:
            duration = float(traj.duration_s)
            ts = np.append(np.arange(0.0, duration, SAMPLE_DT_S), duration)
            p, _, _ = (np.asarray(x, dtype=float).reshape(-1, 3) for x in traj.sample(ts))
            ground = np.asarray(traj.is_ground(ts), dtype=bool).reshape(-1)
            samples = p
            row_traj = [[float(t), *map(float, q), bool(g)] for t, q, g in zip(ts, p, ground)]
        message = crash if crash is not None else (getattr(res, "message", "") or "")
        t1 = time.perf_counter()
        self.mcap.voxels(t_ns, *self._voxel_centres())
        self.mcap.plan(t_ns, samples, status, message, fallback, duration, pose.position_m, self.goal)
        if self.rerun is not None:
            pred = self.prediction
            self.rerun.maps(t_rel, self.omap.occupied(), pred.predicted if pred is not None
                            else np.zeros(self.grid.shape, bool),
                            pred.layer.classes if pred is not None else np.zeros(self.grid.shape, np.uint8))
            self.rerun.plan(t_rel, samples, [r[4] for r in row_traj], status, fallback)
        self.wall["write"] += time.perf_counter() - t1
        return {"plan": self.n_plans - 1, "frame": index, "t_s": t_rel, "stamp_ns": t_ns, "pose": _pose_dict(pose),
                "velocity_mps": [float(v) for v in pose.velocity_mps], "goal_m": [float(v) for v in self.goal],
                "status": status, "first_status": first_status, "fallback": fallback, "message": message,
                "duration_s": duration, "trajectory": row_traj, "wall_s": wall}

    def _voxel_centres(self) -> tuple[np.ndarray, np.ndarray]:
        occ = self.grid.index_to_world(np.argwhere(self.omap.occupied()))
        if self.prediction is None:
            return occ, np.zeros((0, 3))
        return occ, self.grid.index_to_world(np.argwhere(self.prediction.predicted))

    # ----- the end -----------------------------------------------------------------------------------
    def _finish(self, counts: dict, pose_rules: dict, t_first: int, t_last: int) -> dict:
        s, grid = self.s, self.grid
        t0 = time.perf_counter()
        predicted = (self.prediction.predicted if self.prediction is not None
                     else np.zeros(grid.shape, dtype=bool))
        predicted_classes = (self.prediction.layer.classes if self.prediction is not None
                             else np.full(grid.shape, 255, dtype=np.uint8))
        occupied = self.omap.occupied()
        known = self.omap.known()
        np.savez_compressed(self.out / "map.npz", occupied=occupied, known=known, predicted=predicted,
                            predicted_classes=predicted_classes, log_odds=np.asarray(self.omap.log_odds),
                            ground_class=np.asarray(self.omap.ground_class),
                            origin_m=np.asarray(grid.origin_m, dtype=np.float64), voxel_m=np.float64(grid.voxel_m),
                            shape=np.asarray(grid.shape, dtype=np.int64))
        if self.calls:
            (self.out / "predictions" / "index.json").write_text(json.dumps(
                {"format": 1, "sequence": SEQUENCE, "calls": self.calls}, indent=1) + "\n")
        self.wall["write"] += time.perf_counter() - t0
        if self.pixels.invalid:
            warnings.warn(f"{self.rec.path}: topic {s.depth_topic}: dropped {self.pixels.invalid} of "
                          f"{self.pixels.total} used pixels with NaN, zero or negative depth (no measurement)",
                          RuntimeWarning, stacklevel=3)
        pred = self.method.predictor
        return {
            "format": 1, "method": self.method.name,
            "network": None if pred is None else {"model": getattr(pred, "model_name", type(pred).__name__),
                                                  "dtype": getattr(pred, "dtype_name", None),
                                                  "update_rule": self.method.update_rule},
            "goal_m": [float(v) for v in self.goal], "clock": s.clock,
            "topics": {"depth": s.depth_topic, "pose": s.odom_topic, "camera_info": s.camera_info_topic},
            "intrinsics": self.intr.to_dict(), "camera_mount": self.mount.to_dict(),
            "pixel_stride": s.pixel_stride, "every": s.every, "max_frames": s.max_frames,
            "pose_tolerance_s": s.pose_tolerance_s, "frames": counts, "frame_poses": pose_rules,
            "pixels": self.pixels.to_dict(),
            "time_s": {"first_stamp_ns": t_first, "last_stamp_ns": t_last, "span": (t_last - t_first) * 1e-9},
            "frame_period_s": self.cfg.camera_period_s,
            "evidence_frames_per_frame": self.cfg.evidence_rate_hz * self.cfg.camera_period_s,
            "perceive_every_s": self.cfg.perception_period_s, "plan_every_s": self.cfg.replan_period_s,
            "episode_config": to_dict(self.cfg),
            "planner_config": None if s.planner is None else to_dict(s.planner),
            "perception_calls": len(self.calls),
            "plans": {"total": self.n_plans, "by_status": dict(sorted(self.statuses.items())),
                      "fallback": self.n_fallback},
            "map": {"grid": grid.to_dict(), "occupied_voxels": int(occupied.sum()), "known_voxels": int(known.sum()),
                    "predicted_voxels": int(predicted.sum())},
            "mcap_messages": dict(self.mcap.counts),
            "files": {name: str(self.out / name) for name in OUTPUT_FILES if (self.out / name).exists()},
            "wall_s": dict(self.wall),
        }


def _next_due(t_first: int, t_ns: int, period_ns: int) -> int:
    """The first multiple of the period after `t_ns` (counted from the first frame)."""
    k = (t_ns - t_first) // period_ns + 1
    return t_first + k * period_ns


def _pose_dict(pose) -> dict:
    p = pose.position_m
    return {"x_m": float(p[0]), "y_m": float(p[1]), "z_m": float(p[2]), "yaw_rad": yaw_of(pose.rotation),
            "rule": pose.rule}


__all__ = ["CLOCKS", "OUTPUT_FILES", "SAMPLE_DT_S", "SEQUENCE", "ReplaySettings", "replay"]
