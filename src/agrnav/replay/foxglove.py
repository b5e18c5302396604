"""`replay.mcap`: what a replay saw and decided, as an MCAP file that Foxglove opens (JSON messages).

Channels (docs/CONTRACTS.md, "Replay"; every message is JSON with a JSON-schema schema of the Foxglove
name given, frame "world" = the recording's pose frame, log time = the recording's time of the frame):

- `/agrnav/pose` (`foxglove.PoseInFrame`), one per fused depth frame: the robot's pose;
- `/tf` (`foxglove.FrameTransform`), one per fused depth frame: world -> base_link, the robot's pose;
- `/agrnav/map/occupied` (`foxglove.PointCloud`), one per plan call and one after the last frame: the
  centres of the observed occupied voxels (float32 x, y, z);
- `/agrnav/map/predicted` (`foxglove.PointCloud`), with `/agrnav/map/occupied`: the centres of the predicted
  voxels (none for a method without a network);
- `/agrnav/plan` (`foxglove.PosesInFrame`), one per plan call: the trajectory sampled every 0.1 s, each pose
  headed along the path (no poses when the plan failed);
- `/agrnav/plan_status` (`agrnav.PlanStatus`, our schema), one per plan call: status, message, fallback,
  duration, the robot's position and the goal.

`mcap` is imported on first use (the `replay` extra).
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np

from agrnav.errors import BadArgumentError

WORLD_FRAME = "world"
BODY_FRAME = "base_link"

_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                          "nsec": {"type": "integer", "minimum": 0}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}


def _schema(title: str, properties: dict) -> dict:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
            "properties": properties}


#: The JSON schemas, by schema name (the fields of Foxglove's message schemas of those names).
SCHEMAS = {
    "foxglove.PoseInFrame": _schema("foxglove.PoseInFrame", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}),
    "foxglove.FrameTransform": _schema("foxglove.FrameTransform", {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
        "translation": _VEC3, "rotation": _QUAT}),
    "foxglove.PointCloud": _schema("foxglove.PointCloud", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE,
        "point_stride": {"type": "integer", "minimum": 0},
        "fields": {"type": "array", "items": {"type": "object", "properties": {
            "name": {"type": "string"}, "offset": {"type": "integer", "minimum": 0},
            "type": {"type": "integer", "description": "NumericType: 7 = FLOAT32"}}}},
        "data": {"type": "string", "contentEncoding": "base64"}}),
    "foxglove.PosesInFrame": _schema("foxglove.PosesInFrame", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "poses": {"type": "array", "items": _POSE}}),
    "agrnav.PlanStatus": _schema("agrnav.PlanStatus", {
        "timestamp": _TIME, "status": {"type": "string"}, "message": {"type": "string"},
        "fallback": {"type": "boolean"}, "duration_s": {"type": ["number", "null"]},
        "position": _VEC3, "goal": _VEC3}),
}

#: topic -> schema name, in the order the channels are registered.
CHANNELS = {
    "/agrnav/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
    "/agrnav/map/occupied": "foxglove.PointCloud",
    "/agrnav/map/predicted": "foxglove.PointCloud",
    "/agrnav/plan": "foxglove.PosesInFrame",
    "/agrnav/plan_status": "agrnav.PlanStatus",
}
#: Foxglove's NumericType of float32 (PackedElementField.type).
FLOAT32 = 7


def _time(t_ns: int) -> dict:
    t = max(int(t_ns), 0)
    return {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}


def _vec(p) -> dict:
    return {k: float(v) for k, v in zip("xyz", p)}


def _quat(q) -> dict:
    return {k: float(v) for k, v in zip("xyzw", q)}


def yaw_quaternion(yaw_rad: float) -> np.ndarray:
    """(x, y, z, w) of a rotation by `yaw_rad` about z."""
    return np.array([0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2)])


def point_cloud(t_ns: int, points_m: np.ndarray) -> dict:
    """A foxglove.PointCloud of float32 x, y, z points in the world frame."""
    pts = np.ascontiguousarray(np.asarray(points_m, dtype="<f4").reshape(-1, 3))
    return {"timestamp": _time(t_ns), "frame_id": WORLD_FRAME,
            "pose": {"position": _vec((0, 0, 0)), "orientation": _quat((0, 0, 0, 1))}, "point_stride": 12,
            "fields": [{"name": k, "offset": 4 * i, "type": FLOAT32} for i, k in enumerate("xyz")],
            "data": base64.b64encode(pts.tobytes()).decode("ascii")}


def decode_point_cloud(msg: dict) -> np.ndarray:
    """float32 [N, 3] of a `point_cloud` message (for readers of the file and the tests)."""
    raw = base64.b64decode(msg["data"])
    return np.frombuffer(raw, dtype="<f4").reshape(-1, 3)


class ReplayMcap:
    """The writer of `replay.mcap` (one instance per replay; `close()` finishes the file)."""

    def __init__(self, path: str | Path) -> None:
        try:
            from mcap.writer import Writer
        except ImportError as e:
            from agrnav.replay.recording import INSTALL_HINT

            raise BadArgumentError(f"agrnav replay: expected the optional package mcap, found it missing ({e}); "
                                   f"install the replay extra: {INSTALL_HINT}") from None
        self.path = Path(path)
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="agrnav replay")
        schema_ids = {name: self._writer.register_schema(name=name, encoding="jsonschema",
                                                         data=json.dumps(s).encode("utf-8"))
                      for name, s in SCHEMAS.items()}
        self._channels = {topic: self._writer.register_channel(topic=topic, message_encoding="json",
                                                               schema_id=schema_ids[name])
                          for topic, name in CHANNELS.items()}
        self.counts = dict.fromkeys(CHANNELS, 0)

    def write(self, topic: str, t_ns: int, message: dict) -> None:
        t = max(int(t_ns), 0)
        self._writer.add_message(self._channels[topic], log_time=t, publish_time=t,
                                 data=json.dumps(message, separators=(",", ":")).encode("utf-8"),
                                 sequence=self.counts[topic])
        self.counts[topic] += 1

    def pose(self, t_ns: int, position_m, quaternion_xyzw) -> None:
        """The robot's pose: `/agrnav/pose` and the world -> base_link transform on `/tf`."""
        pose = {"position": _vec(position_m), "orientation": _quat(quaternion_xyzw)}
        self.write("/agrnav/pose", t_ns, {"timestamp": _time(t_ns), "frame_id": WORLD_FRAME, "pose": pose})
        self.write("/tf", t_ns, {"timestamp": _time(t_ns), "parent_frame_id": WORLD_FRAME,
                                 "child_frame_id": BODY_FRAME, "translation": _vec(position_m),
                                 "rotation": _quat(quaternion_xyzw)})

    def voxels(self, t_ns: int, occupied_m: np.ndarray, predicted_m: np.ndarray) -> None:
        """Voxel centres [N, 3] of the observed occupied and the predicted voxels."""
        self.write("/agrnav/map/occupied", t_ns, point_cloud(t_ns, occupied_m))
        self.write("/agrnav/map/predicted", t_ns, point_cloud(t_ns, predicted_m))

    def plan(self, t_ns: int, samples_m: np.ndarray, status: str, message: str, fallback: bool,
             duration_s: float | None, position_m, goal_m) -> None:
        """The planned trajectory (positions [N, 3], headed along the path) and its status."""
        pts = np.asarray(samples_m, dtype=float).reshape(-1, 3)
        poses = []
        for i, p in enumerate(pts):
            d = pts[min(i + 1, len(pts) - 1)] - pts[max(i - 1, 0)]
            yaw = math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 1e-9 else 0.0
            poses.append({"position": _vec(p), "orientation": _quat(yaw_quaternion(yaw))})
        self.write("/agrnav/plan", t_ns, {"timestamp": _time(t_ns), "frame_id": WORLD_FRAME, "poses": poses})
        self.write("/agrnav/plan_status", t_ns, {"timestamp": _time(t_ns), "status": status, "message": message,
                                                 "fallback": bool(fallback), "duration_s": duration_s,
                                                 "position": _vec(position_m), "goal": _vec(goal_m)})

    def close(self) -> None:
        if self._writer is not None:
            try:
                self._writer.finish()
            finally:
                self._file.close()
                self._writer = None


__all__ = ["BODY_FRAME", "CHANNELS", "FLOAT32", "SCHEMAS", "WORLD_FRAME", "ReplayMcap", "decode_point_cloud",
           "point_cloud", "yaw_quaternion"]
