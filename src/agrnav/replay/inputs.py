"""What a replay reads from the recording before its frame loop (agrnav.replay.run): the time of a message
by the chosen clock, the camera's intrinsics, the pose track, a check of the first depth frame, and the map's
extent around the poses."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from agrnav.errors import BadInputFileError
from agrnav.replay.frames import CameraMount, DepthRays, PoseTrack
from agrnav.replay.recording import (
    CAMERA_INFO,
    Intrinsics,
    Recording,
    camera_info_intrinsics,
    decode_depth,
    decode_pose,
    stamp_ns,
)
from agrnav.replay.settings import ReplaySettings, _finite


def _stamp(msg, log_ns: int, clock: str, where: str) -> int:
    if clock == "log":
        return log_ns
    t = stamp_ns(msg)
    if t <= 0:
        raise BadInputFileError(f"{where}: expected a header stamp > 0 (--clock header), found {t}; replay with "
                                f"--clock log to use the recording's log times instead")
    return t


def _intrinsics(rec: Recording, s: ReplaySettings) -> Intrinsics:
    if s.intrinsics is not None:
        fx, fy, cx, cy = (_finite(v, f"--{n}") for v, n in zip(s.intrinsics, ("fx", "fy", "cx", "cy")))
        return Intrinsics(fx, fy, cx, cy)
    rec.require(s.camera_info_topic, (CAMERA_INFO,), "--camera-info-topic")
    for index, _, msg in rec.messages(s.camera_info_topic):
        return camera_info_intrinsics(msg, f"{rec.path}: topic {s.camera_info_topic}: message {index}")
    raise BadInputFileError(f"{rec.path}: topic {s.camera_info_topic}: expected a CameraInfo message, found none")


def _poses(rec: Recording, s: ReplaySettings, msgtype: str) -> tuple[PoseTrack, str]:
    t, p, q, frame = [], [], [], ""
    for index, log_ns, msg in rec.messages(s.odom_topic):
        where = f"{rec.path}: topic {s.odom_topic}: message {index}"
        sample = decode_pose(msg, msgtype, where)
        t.append(_stamp(msg, log_ns, s.clock, where))
        p.append(sample.position_m)
        q.append(sample.quaternion_xyzw)
        frame = frame or sample.frame_id
    return PoseTrack(t, p, q), frame


def _first_frame(rec: Recording, s: ReplaySettings, intr: Intrinsics) -> None:
    """Decode the first depth frame up front, so that a recording whose frames cannot be replayed (another
    encoding, a short image, an image of another size than the camera info's, no stamp) is refused before
    the output folder is touched; later frames are checked as they come."""
    for index, log_ns, msg in rec.messages(s.depth_topic):
        where = f"{rec.path}: topic {s.depth_topic}: message {index}"
        _stamp(msg, log_ns, s.clock, where)
        DepthRays(intr, decode_depth(msg, where).depth_m.shape, s.pixel_stride)
        return


def _map_grid(track: PoseTrack, s: ReplaySettings, cfg, mount: CameraMount):
    """The map: `--map-bounds` in x-y, else the poses' x-y extent grown by the map's range plus the camera's
    offset; z from the ground (0) to `EpisodeConfig.map_height_m`; the memory check of `map_grid`."""
    from agrnav.sim.episode_config import map_grid

    if s.map_bounds_m is not None:
        lo_xy, hi_xy = np.asarray(s.map_bounds_m[:2], float), np.asarray(s.map_bounds_m[2:], float)
    else:
        margin = cfg.occupancy.max_range_m + float(np.linalg.norm(mount.offset_m))
        lo_xy = track.positions_m[:, :2].min(axis=0) - margin
        hi_xy = track.positions_m[:, :2].max(axis=0) + margin
    extent = SimpleNamespace(name="replay map (--map-bounds)", bounds_min_m=(float(lo_xy[0]), float(lo_xy[1]), 0.0),
                             bounds_max_m=(float(hi_xy[0]), float(hi_xy[1]), float(cfg.map_height_m)))
    return map_grid(extent, cfg)

