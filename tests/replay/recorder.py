"""Test recordings: depth frames of the simulator's camera along a short path, written as ROS 1 / ROS 2 bags.

The frames are the rays of `agrnav.world.camera.DepthCamera` (stride 8: 80 x 60 rays, the simulator's)
as a depth image: pinhole depth where a ray returned, +inf where it saw nothing within range and -inf
where it saw something too near (docs/CONTRACTS.md, "Replay"). The simulator puts the ray of block
(row i, column j) through the block's centre u = 8 j + 4 in its own pixel coordinates (pixel centres at
half-integers, cx = width / 2); in the ROS convention of K (pixel centres at whole coordinates) that
80 x 60 image has fx' = fx / 8 and cx' = (cx - 4) / 8, which gives the same rays exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agrnav.sim.episode_config import EpisodeConfig
from agrnav.world.camera import CameraConfig, CameraPose, DepthCamera
from agrnav.world.primitives import CLS_CAR, CLS_ROAD, Box, GroundPatch
from agrnav.world.world import World

STRIDE = 8
CAMERA = CameraConfig(stride_px=STRIDE)
CAMERA_HEIGHT_M = EpisodeConfig().camera_height_m
DEPTH_TOPIC = "/camera/depth/image_rect_raw"
INFO_TOPIC = "/camera/depth/camera_info"
ODOM_TOPIC = "/odom"
T0_NS = 1_700_000_000_000_000_000
FRAME_DT_NS = 200_000_000  # 5 Hz, the simulator's camera period


def crafted_world() -> World:
    """A 20 x 20 m room floor with one low car-sized box across the way from start (-6, 0) to goal (6, 0)."""
    floor = GroundPatch((-10.0, -10.0), (10.0, 10.0), CLS_ROAD)
    box = Box((-1.6, -1.4, 0.0), (-0.9, 1.4, 1.0), CLS_CAR)
    return World("replay_test", 0, (-10.0, -10.0, 0.0), (10.0, 10.0, 5.0), (floor, box), (-6.0, 0.0, 0.0),
                 (6.0, 0.0, 0.0))


def ros_intrinsics(cfg: CameraConfig = CAMERA) -> tuple[float, float, float, float, int, int]:
    """(fx, fy, cx, cy, width, height) of the strided image in the ROS convention (module doc)."""
    s = cfg.stride_px
    cx, cy = cfg.principal_point_px
    rows, cols = cfg.image_shape
    return cfg.fx_px / s, cfg.fy_px / s, (cx - s / 2) / s, (cy - s / 2) / s, cols, rows


@dataclass(frozen=True)
class Frame:
    t_ns: int
    position_m: np.ndarray  # the robot's (body) position
    yaw_rad: float
    depth_m: np.ndarray     # float64 [rows, cols]: pinhole depth, +inf no return, -inf too near

    @property
    def camera_pose(self) -> CameraPose:
        return CameraPose(tuple(self.position_m + np.array([0.0, 0.0, CAMERA_HEIGHT_M])), self.yaw_rad, 0.0)


def render(world: World, n: int = 10, speed_mps: float = 1.0) -> list[Frame]:
    """`n` frames 0.2 s apart along x from the start at `speed_mps`, turning slowly (yaw -0.1 .. 0.1 rad)."""
    cam = DepthCamera(CAMERA)
    frames = []
    for k in range(n):
        t = k * FRAME_DT_NS * 1e-9
        p = np.array([world.start_m[0] + speed_mps * t, 0.05 * math.sin(t), 0.0])
        yaw = -0.1 + 0.2 * k / max(n - 1, 1)
        f = Frame(T0_NS + k * FRAME_DT_NS, p, yaw, np.zeros(0))
        rays = cam.cast(world, f.camera_pose)
        depth, _ = cam.depth_image(world, f.camera_pose)
        depth = depth.reshape(-1).copy()
        hit = np.isfinite(rays.t_m)
        depth[~hit & ~rays.too_near] = np.inf
        depth[rays.too_near] = -np.inf
        frames.append(Frame(f.t_ns, p, yaw, depth.reshape(CAMERA.image_shape)))
    return frames


def odometry(frames: list[Frame]) -> list[tuple[int, np.ndarray, float]]:
    """(t_ns, position, yaw) at every frame's time and half way between frames (10 Hz odometry)."""
    out = []
    for a, b in zip(frames, frames[1:] + [None]):
        out.append((a.t_ns, a.position_m, a.yaw_rad))
        if b is not None:
            out.append(((a.t_ns + b.t_ns) // 2, (a.position_m + b.position_m) / 2, (a.yaw_rad + b.yaw_rad) / 2))
    return out


def _typestore(ros: int):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)


def _header(ts, ros: int, t_ns: int, frame_id: str, seq: int = 0):
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
    return Header(seq=seq, stamp=stamp, frame_id=frame_id) if ros == 1 else Header(stamp=stamp, frame_id=frame_id)


def image_msg(ts, ros: int, t_ns: int, depth_m: np.ndarray, encoding: str = "32FC1", seq: int = 0,
              big_endian: bool = False, pad: int = 0):
    """A sensor_msgs/Image of `depth_m` in `encoding` (16UC1: mm, 0 where not finite); rows padded by `pad` bytes."""
    if encoding == "16UC1":
        d = np.where(np.isfinite(depth_m), np.round(depth_m * 1000.0), 0).astype(np.uint16)
    else:
        d = depth_m.astype(np.float32 if encoding == "32FC1" else np.float64)
    d = d.astype(d.dtype.newbyteorder(">" if big_endian else "<"))
    rows = d.reshape(d.shape[0], -1).view(np.uint8)
    if pad:
        rows = np.concatenate([rows, np.zeros((rows.shape[0], pad), dtype=np.uint8)], axis=1)
    Image = ts.types["sensor_msgs/msg/Image"]
    return Image(header=_header(ts, ros, t_ns, "camera_depth_optical_frame", seq), height=d.shape[0],
                 width=d.shape[1], encoding=encoding, is_bigendian=int(big_endian), step=rows.shape[1],
                 data=np.ascontiguousarray(rows).reshape(-1))


def info_msg(ts, ros: int, t_ns: int, intrinsics=None):
    fx, fy, cx, cy, w, h = ros_intrinsics() if intrinsics is None else intrinsics
    Info = ts.types["sensor_msgs/msg/CameraInfo"]
    Roi = ts.types["sensor_msgs/msg/RegionOfInterest"]
    k = np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], dtype=np.float64)
    r = np.eye(3).reshape(-1)
    p = np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], dtype=np.float64)
    names = ("D", "K", "R", "P") if ros == 1 else ("d", "k", "r", "p")
    mats = dict(zip(names, (np.zeros(5), k, r, p)))
    return Info(header=_header(ts, ros, t_ns, "camera_depth_optical_frame"), height=h, width=w,
                distortion_model="plumb_bob", binning_x=0, binning_y=0,
                roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False), **mats)


def _pose(ts, position, yaw, quaternion=None):
    Pose = ts.types["geometry_msgs/msg/Pose"]
    Point = ts.types["geometry_msgs/msg/Point"]
    Quat = ts.types["geometry_msgs/msg/Quaternion"]
    q = quaternion if quaternion is not None else (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    return Pose(position=Point(x=float(position[0]), y=float(position[1]), z=float(position[2])),
                orientation=Quat(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def odom_msg(ts, ros: int, t_ns: int, position, yaw, quaternion=None):
    Odometry = ts.types["nav_msgs/msg/Odometry"]
    PoseCov = ts.types["geometry_msgs/msg/PoseWithCovariance"]
    TwistCov = ts.types["geometry_msgs/msg/TwistWithCovariance"]
    Twist = ts.types["geometry_msgs/msg/Twist"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    return Odometry(header=_header(ts, ros, t_ns, "odom"), child_frame_id="base_link",
                    pose=PoseCov(pose=_pose(ts, position, yaw, quaternion), covariance=np.zeros(36)),
                    twist=TwistCov(twist=Twist(linear=zero, angular=zero), covariance=np.zeros(36)))


def pose_stamped_msg(ts, ros: int, t_ns: int, position, yaw):
    PoseStamped = ts.types["geometry_msgs/msg/PoseStamped"]
    return PoseStamped(header=_header(ts, ros, t_ns, "odom"), pose=_pose(ts, position, yaw))


def write_recording(path: Path, ros: int, messages: list[tuple[str, str, int, object]], storage: str = "sqlite3"
                    ) -> Path:
    """Write (topic, msgtype, log time ns, message) rows as a ROS 1 `.bag` (ros=1) or a ROS 2 bag folder
    (ros=2, storage sqlite3 or mcap); returns the path."""
    ts = _typestore(ros)
    if ros == 1:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer
        writer = Writer(path, version=9,
                        storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    conns = {}
    with writer as w:
        for topic, msgtype, t_ns, msg in sorted(messages, key=lambda m: m[2]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_ros1(msg, msgtype) if ros == 1 else ts.serialize_cdr(msg, msgtype)
            w.write(conns[topic], t_ns, data)
    return path


def recording_messages(frames: list[Frame], ros: int, encoding: str = "32FC1", extra_frames: int = 0,
                       pose_type: str = "odometry") -> list[tuple[str, str, int, object]]:
    """The rows of a test recording: the frames' depth images and camera info, odometry at 10 Hz, and
    `extra_frames` more depth frames past the last pose (they find no pose)."""
    ts = _typestore(ros)
    rows = []
    for k, f in enumerate(frames):
        rows.append((DEPTH_TOPIC, "sensor_msgs/msg/Image", f.t_ns, image_msg(ts, ros, f.t_ns, f.depth_m, encoding, k)))
        rows.append((INFO_TOPIC, "sensor_msgs/msg/CameraInfo", f.t_ns, info_msg(ts, ros, f.t_ns)))
    for j in range(extra_frames):
        t = frames[-1].t_ns + (j + 1) * 5 * FRAME_DT_NS
        rows.append((DEPTH_TOPIC, "sensor_msgs/msg/Image", t, image_msg(ts, ros, t, frames[-1].depth_m, encoding)))
    for t, p, yaw in odometry(frames):
        if pose_type == "odometry":
            rows.append((ODOM_TOPIC, "nav_msgs/msg/Odometry", t, odom_msg(ts, ros, t, p, yaw)))
        else:
            rows.append((ODOM_TOPIC, "geometry_msgs/msg/PoseStamped", t, pose_stamped_msg(ts, ros, t, p, yaw)))
    return rows


def typestore(ros: int):
    return _typestore(ros)
