"""A ROS 1 / ROS 2 recording, opened with `rosbags` (pure Python, no ROS install), and its messages as numbers.

What `agrnav replay` reads (docs/CONTRACTS.md, "Replay"):
- recordings: a ROS 1 `.bag` file; a ROS 2 bag folder (holding `metadata.yaml`; storage sqlite3 or mcap);
  a standalone ROS 2 `.mcap` file (CDR messages with their definitions, as `ros2 bag record -s mcap`
  writes them);
- depth frames: `sensor_msgs/Image` with encoding `16UC1` (millimetres; 0 = no measurement) or
  `32FC1` / `64FC1` (metres; NaN or 0 = no measurement, +Inf = no return within the sensor's range,
  -Inf = too near, the ROS convention for float ranges), either byte order, rows padded to `step`;
- intrinsics: `sensor_msgs/CameraInfo` (K; the image's width and height; binning and ROI unset);
- poses: `nav_msgs/Odometry`, `geometry_msgs/PoseStamped` or `geometry_msgs/PoseWithCovarianceStamped`.

`rosbags` and its readers are imported on first use (the `replay` extra:
`pip install -c constraints.txt -e ".[replay]"`). Every failure names the recording (and the topic and
message where it has one), what was expected and what was found (docs/bad_inputs.md rows 5 and 8):
a missing path, a path of another kind, a file the readers cannot parse, a topic the recording does not
hold (the error lists the topics it has, with their types), a message type other than the accepted
ones, an unsupported encoding, an image whose data is not `step * height` bytes, a NaN pose or a
zero quaternion.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agrnav.errors import AgrnavError, BadArgumentError, BadInputFileError, install_hint, is_real

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
#: Message types accepted on the pose topic.
POSE_TYPES = (ODOMETRY, POSE_STAMPED, POSE_COV_STAMPED)
#: Depth encodings: name -> (numpy kind and size, metres per unit).
DEPTH_ENCODINGS = {"16UC1": ("u2", 1e-3), "32FC1": ("f4", 1.0), "64FC1": ("f8", 1.0)}
#: The install line of the optional dependencies.
INSTALL_HINT = install_hint("replay")


def _rosbags():
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as e:
        raise BadArgumentError(f"agrnav replay: expected the optional package rosbags, found it missing ({e}); "
                               f"install the replay extra: {INSTALL_HINT}") from None
    return AnyReader, Stores, get_typestore


def recording_kind(path: str | Path) -> str:
    """"ros1" (a `.bag` file), "ros2" (a bag folder with metadata.yaml) or "mcap" (a `.mcap` file);
    BadInputFileError naming the path otherwise."""
    p = Path(path)
    expected = "a ROS 1 .bag file, a ROS 2 bag folder (holding metadata.yaml) or a ROS 2 .mcap file"
    if not p.exists():
        raise BadInputFileError(f"{p}: expected {expected}, found no such file or folder")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            names = sorted(q.name for q in p.iterdir())[:12]
            raise BadInputFileError(f"{p}: expected {expected}, found a folder without metadata.yaml "
                                    f"(holding {names})")
        return "ros2"
    suffix = p.suffix.lower()
    if suffix == ".bag":
        return "ros1"
    if suffix == ".mcap":
        return "mcap"
    raise BadInputFileError(f"{p}: expected {expected}, found a file ending in {p.suffix!r}")


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str
    count: int


class Recording:
    """An open recording: `with Recording(path) as rec: rec.require(...); rec.messages(topic)`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.kind = recording_kind(self.path)
        self._reader = None
        self.topics: dict[str, Topic] = {}

    def __enter__(self) -> Recording:
        AnyReader, Stores, get_typestore = _rosbags()
        # The standard messages' definitions for recordings that do not carry them (ROS 2 sqlite3 bags of
        # Humble and earlier store none): those of ROS 1 Noetic or ROS 2 Humble, whose layouts of the messages
        # read here are those of every distribution since.
        default = get_typestore(Stores.ROS1_NOETIC if self.kind == "ros1" else Stores.ROS2_HUMBLE)
        try:
            reader = AnyReader([self.path], default_typestore=default)
            reader.open()
            # and for recordings that carry the definitions of some types only
            missing = {k: v for k, v in default.fielddefs.items()
                       if k in (IMAGE, CAMERA_INFO, *POSE_TYPES) and k not in reader.typestore.fielddefs}
            if missing:
                reader.typestore.register({k: v for k, v in default.fielddefs.items()
                                           if k not in reader.typestore.fielddefs})
        except Exception as e:  # noqa: BLE001 - any parser failure on a corrupt file is the file's error
            raise BadInputFileError(f"{self.path}: expected a readable {self.kind} recording, found one the reader "
                                    f"cannot open ({type(e).__name__}: {e})") from None
        self._reader = reader
        try:
            for name, info in reader.topics.items():
                self.topics[name] = Topic(name, str(info.msgtype), int(info.msgcount))
        except Exception as e:  # noqa: BLE001
            self.close()
            raise BadInputFileError(f"{self.path}: expected a readable topic list, found an error "
                                    f"({type(e).__name__}: {e})") from None
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._reader is not None:
            try:
                self._reader.close()
            finally:
                self._reader = None

    @property
    def storage(self) -> str:
        """"bag" (ROS 1), "sqlite3" or "mcap" (ROS 2)."""
        if self.kind == "ros1":
            return "bag"
        if self.kind == "mcap":
            return "mcap"
        import yaml

        try:
            meta = yaml.safe_load((self.path / "metadata.yaml").read_text(encoding="utf-8", errors="replace"))
            return str(meta["rosbag2_bagfile_information"]["storage_identifier"])
        except (yaml.YAMLError, KeyError, TypeError):  # the reader opened it, so this is only the label
            return "unknown"

    def topic_list(self) -> str:
        return ", ".join(f"{t.name} ({t.msgtype}, {t.count} messages)" for t in self.topics.values()) or "none"

    def require(self, topic: str, types: tuple[str, ...], flag: str) -> Topic:
        """The topic `topic` (named by the command-line flag `flag`), whose type must be one of `types`."""
        if topic not in self.topics:
            raise BadArgumentError(f"{flag} {topic}: expected a topic of {self.path}, found none of that name; the "
                                   f"recording holds {self.topic_list()}")
        t = self.topics[topic]
        if t.msgtype not in types:
            raise BadInputFileError(f"{self.path}: topic {topic} ({flag}): expected messages of type "
                                    f"{' or '.join(types)}, found {t.msgtype}")
        if t.count == 0:
            raise BadInputFileError(f"{self.path}: topic {topic} ({flag}): expected at least one message, found 0")
        return t

    def log_times(self, topic: str, every: int = 1, limit: int | None = None) -> list[int]:
        """Log times (ns) of every `every`-th message on `topic`, at most `limit` of them; the messages are
        read but not decoded."""
        reader = self._open_reader()
        conns = [c for c in reader.connections if c.topic == topic]
        kept: list[int] = []
        try:
            for i, (_, log_ns, _) in enumerate(reader.messages(connections=conns)):
                if i % every == 0:
                    kept.append(int(log_ns))
                    if limit is not None and len(kept) >= limit:
                        break
        except Exception as e:  # noqa: BLE001 - a torn chunk is the file's error
            raise BadInputFileError(f"{self.path}: topic {topic}: expected readable messages, found an error "
                                    f"({type(e).__name__}: {e})") from None
        return kept

    def _open_reader(self):
        if self._reader is None:
            raise BadArgumentError(f"{self.path}: expected an open recording, found it closed")
        return self._reader

    def messages(self, topic: str) -> Iterator[tuple[int, int, object]]:
        """(index on the topic, log time ns, message) of every message on `topic`, in log-time order."""
        reader = self._open_reader()
        conns = [c for c in reader.connections if c.topic == topic]
        index = -1
        try:
            for conn, log_ns, raw in reader.messages(connections=conns):
                index += 1
                yield index, int(log_ns), reader.deserialize(raw, conn.msgtype)
        except AgrnavError:
            raise
        except Exception as e:  # noqa: BLE001 - a torn chunk or a bad message is the file's error
            raise BadInputFileError(f"{self.path}: topic {topic}: expected readable messages, found an error at "
                                    f"message {index + 1} ({type(e).__name__}: {e})") from None


# ----- messages as numbers --------------------------------------------------------------------------------
def stamp_ns(msg) -> int:
    """The header stamp of `msg` in nanoseconds (0 when the recorder left it unset)."""
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


@dataclass(frozen=True)
class DepthImage:
    """One depth frame in metres, float64 [rows, cols]; NaN = no measurement, +inf = no return within
    range, -inf = too near (16UC1's 0 becomes NaN)."""

    depth_m: np.ndarray
    encoding: str
    frame_id: str


def decode_depth(msg, where: str) -> DepthImage:
    """A `sensor_msgs/Image` depth frame as metres; `where` names the recording, topic and message in errors."""
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        raise BadInputFileError(f"{where}: expected a depth image with encoding {' or '.join(DEPTH_ENCODINGS)}, "
                                f"found encoding {enc!r}")
    kind, scale = DEPTH_ENCODINGS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    dtype = np.dtype((">" if int(msg.is_bigendian) else "<") + kind)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if h < 1 or w < 1 or step < w * dtype.itemsize:
        raise BadInputFileError(f"{where}: expected height, width >= 1 and step >= width x {dtype.itemsize} bytes "
                                f"({enc}), found height {h}, width {w}, step {step}")
    if data.size != step * h:
        raise BadInputFileError(f"{where}: expected step x height = {step} x {h} = {step * h} bytes of data, "
                                f"found {data.size}")
    rows = data.reshape(h, step)[:, :w * dtype.itemsize]
    values = np.ascontiguousarray(rows).view(dtype).reshape(h, w)
    if kind == "u2":
        depth = values.astype(np.float64) * scale
        depth[values == 0] = np.nan
    else:
        depth = values.astype(np.float64)
    return DepthImage(depth, enc, str(msg.header.frame_id))


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of the depth image in the ROS convention (K of CameraInfo): the pixel in column c,
    row r has image coordinates (u, v) = (c, r), so a pixel's centre is at whole coordinates."""

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int | None = None   # None: any image size
    height_px: int | None = None

    def __post_init__(self) -> None:
        for name in ("fx_px", "fy_px"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v > 0):
                raise BadArgumentError(f"intrinsics {name}: expected a finite number > 0, found {v!r}")
        for name in ("cx_px", "cy_px"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v)):
                raise BadArgumentError(f"intrinsics {name}: expected a finite number, found {v!r}")

    def to_dict(self) -> dict:
        return {"fx_px": self.fx_px, "fy_px": self.fy_px, "cx_px": self.cx_px, "cy_px": self.cy_px,
                "width_px": self.width_px, "height_px": self.height_px}


def camera_info_intrinsics(msg, where: str) -> Intrinsics:
    """Intrinsics from a `sensor_msgs/CameraInfo` (ROS 1 names its matrix K, ROS 2 k)."""
    k = getattr(msg, "k", None)
    if k is None:
        k = getattr(msg, "K", None)
    k = np.asarray(k, dtype=np.float64).reshape(-1) if k is not None else np.zeros(0)
    if k.size != 9:
        raise BadInputFileError(f"{where}: expected a 3 x 3 camera matrix K (9 values), found {k.size} values")
    fx, fy, cx, cy = float(k[0]), float(k[4]), float(k[2]), float(k[5])
    if not (math.isfinite(fx) and math.isfinite(fy) and fx > 0 and fy > 0 and math.isfinite(cx)
            and math.isfinite(cy)):
        raise BadInputFileError(f"{where}: expected K with focal lengths fx, fy > 0 (a calibrated camera), found "
                                f"K = {k.tolist()}")
    bx, by = int(getattr(msg, "binning_x", 0)), int(getattr(msg, "binning_y", 0))
    roi = getattr(msg, "roi", None)
    roi_wh = (int(roi.width), int(roi.height)) if roi is not None else (0, 0)
    if bx > 1 or by > 1 or roi_wh != (0, 0):
        raise BadInputFileError(f"{where}: expected a full-resolution image (binning 0 or 1, ROI unset), found "
                                f"binning ({bx}, {by}) and ROI size {roi_wh}; not supported")
    w, h = int(msg.width), int(msg.height)
    return Intrinsics(fx, fy, cx, cy, w or None, h or None)


@dataclass(frozen=True)
class PoseSample:
    position_m: np.ndarray      # float64 [3]
    quaternion_xyzw: np.ndarray  # float64 [4], unit
    frame_id: str


def decode_pose(msg, msgtype: str, where: str) -> PoseSample:
    """The pose of an Odometry / PoseStamped / PoseWithCovarianceStamped message; a NaN or Inf value or a
    quaternion of norm below 1e-6 is an error, another norm is normalised (docs/bad_inputs.md row 8)."""
    pose = msg.pose if msgtype == POSE_STAMPED else msg.pose.pose
    p = np.array([pose.position.x, pose.position.y, pose.position.z], dtype=np.float64)
    o = pose.orientation
    q = np.array([o.x, o.y, o.z, o.w], dtype=np.float64)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        raise BadInputFileError(f"{where}: expected a finite pose, found position {p.tolist()} orientation "
                                f"(x, y, z, w) {q.tolist()}")
    n = float(np.linalg.norm(q))
    if n < 1e-6:
        raise BadInputFileError(f"{where}: expected a rotation quaternion of norm 1, found (x, y, z, w) {q.tolist()} "
                                f"of norm {n:.3g}")
    return PoseSample(p, q / n, str(msg.header.frame_id))


__all__ = ["CAMERA_INFO", "DEPTH_ENCODINGS", "IMAGE", "INSTALL_HINT", "ODOMETRY", "POSE_COV_STAMPED", "POSE_STAMPED",
           "POSE_TYPES", "DepthImage", "Intrinsics", "PoseSample", "Recording", "Topic", "camera_info_intrinsics",
           "decode_depth", "decode_pose", "recording_kind", "stamp_ns"]
