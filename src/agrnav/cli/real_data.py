"""`agrnav predict` (one real point cloud through a checkpoint) and `agrnav replay` (a recorded bag through
the mapping, the network and the planner)."""

from __future__ import annotations

from agrnav.cli.common import (
    _add_plugin_flag,
    _add_setting_flags,
    _load_plugins,
    _positive_float,
    _positive_int,
    _print_json,
)
from agrnav.errors import BadArgumentError


# ----- agrnav predict ----------------------------------------------------------------------------
def _cmd_predict(args) -> int:
    from agrnav.perception.points import SensorPose
    from agrnav.training.predict_points import predict_points

    summary = predict_points(args.points, args.checkpoint, args.out, pose=SensorPose(*args.pose),
                             grid_shape=args.grid, voxel_m=args.voxel_m)
    _print_json(summary)
    return 0


# ----- agrnav replay -----------------------------------------------------------------------------
def _cmd_replay(args) -> int:
    _load_plugins(args)
    from agrnav.config import apply_fields, field_flag_values
    from agrnav.replay import ReplaySettings, replay

    given = [n for n in ("fx", "fy", "cx", "cy") if getattr(args, n) is not None]
    if given and len(given) < 4:
        missing = [f"--{n}" for n in ("fx", "fy", "cx", "cy") if getattr(args, n) is None]
        raise BadArgumentError(f"intrinsics: expected all of --fx --fy --cx --cy (or --camera-info-topic), found "
                               f"{missing} missing")
    from agrnav.sim.episode_config import EpisodeConfig
    from agrnav.sim.methods import planner_from_fields

    fields = field_flag_values(args)
    settings = ReplaySettings(
        bag=args.bag, depth_topic=args.depth_topic, odom_topic=args.odom_topic, goal_m=tuple(args.goal),
        out_dir=args.out, camera_info_topic=args.camera_info_topic,
        intrinsics=(args.fx, args.fy, args.cx, args.cy) if given else None, method=args.method,
        checkpoints_dir=args.checkpoints, perception_dtype=args.perception_dtype, every=args.every,
        max_frames=args.max_frames, plan_every_s=args.plan_every_s, perceive_every_s=args.perceive_every_s,
        pose_tolerance_s=args.pose_tolerance_s, camera_offset_m=tuple(args.camera_offset) if args.camera_offset
        else None, camera_pitch_rad=args.camera_pitch, pixel_stride=args.pixel_stride,
        map_bounds_m=tuple(args.map_bounds) if args.map_bounds else None, clock=args.clock, overwrite=args.overwrite,
        rerun=args.rerun, episode=apply_fields(EpisodeConfig(), fields, "episode"),
        planner=planner_from_fields(fields))
    from tqdm import tqdm

    bar = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, desc="replay frames", unit="frame")
        bar.update(done - bar.n)

    try:
        summary = replay(settings, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    _print_json({k: summary[k] for k in ("method", "frames", "pixels", "perception_calls", "plans", "map", "files")})
    return 0


def _add_predict_command(sub) -> None:
    """`agrnav predict`."""
    p = sub.add_parser("predict", help="one real point cloud (.npy, .bin, .ply, .pcd) through a checkpoint: "
                                       "SemanticKITTI files, an npz and a PNG")
    p.add_argument("--points", required=True, help="point cloud file in the sensor frame (x forward, y left, z up)")
    p.add_argument("--checkpoint", required=True, help="checkpoint folder, e.g. src/agrnav/checkpoints/sconet")
    p.add_argument("--pose", type=float, nargs=4, default=[0.0, 0.0, 0.0, 0.0], metavar=("X", "Y", "Z", "YAW"),
                   help="sensor position (m; Z = height above the ground) and yaw (rad) in the world frame "
                        "(default 0 0 0 0)")
    p.add_argument("--grid", type=_positive_int, nargs=3, metavar=("X", "Y", "Z"),
                   help="window in voxels (default and only allowed value: the checkpoint's)")
    p.add_argument("--voxel-m", type=_positive_float, help="voxel size in metres (default: the checkpoint's)")
    p.add_argument("--out", default="out/predict", help="output folder (default out/predict)")
    p.set_defaults(func=_cmd_predict)



def _add_replay_command(sub, config_flags: bool = True) -> None:
    """`agrnav replay`; `config_flags` as in `build_parser`."""
    p = sub.add_parser("replay", help="a recorded ROS 1 / ROS 2 bag or MCAP file (depth + odometry) through the "
                                      "mapping, the method's network and its planner, frame by frame (no ROS)")
    p.add_argument("bag", help="a ROS 1 .bag file, a ROS 2 bag folder (sqlite3 or mcap) or a ROS 2 .mcap file")
    p.add_argument("--depth-topic", required=True, help="sensor_msgs/Image depth topic (16UC1 mm, 32FC1 / 64FC1 m)")
    p.add_argument("--odom-topic", required=True,
                   help="nav_msgs/Odometry (or geometry_msgs/PoseStamped, PoseWithCovarianceStamped) topic: the "
                        "robot body's pose in the world frame (ground at z = 0)")
    p.add_argument("--camera-info-topic", help="sensor_msgs/CameraInfo topic of the depth image (or --fx ...)")
    for name in ("fx", "fy", "cx", "cy"):
        p.add_argument(f"--{name}", type=float, default=None,
                       help=f"intrinsics without a camera-info topic: {name} in pixels (ROS convention, K)")
    p.add_argument("--goal", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
                   help="goal in the world frame (m); must lie inside the map")
    p.add_argument("--out", required=True, help="output folder (a new or empty one, or --overwrite)")
    p.add_argument("--method", default="agrnav", help="registered method whose network and planner run (default "
                                                      "agrnav; agrnav_nopred, zhang, fan: no network)")
    p.add_argument("--checkpoints", help="folder holding <model>/ checkpoints (default: the shipped ones)")
    p.add_argument("--perception-dtype", default="auto", choices=["auto", "fp32", "bf16", "fp16"],
                   help="network precision (default auto: bf16 on a CPU with native bf16, else fp32)")
    p.add_argument("--every", type=_positive_int, default=1, help="use every n-th depth frame (default 1)")
    p.add_argument("--max-frames", type=_positive_int, help="stop after this many frames (those kept by --every)")
    p.add_argument("--plan-every-s", type=_positive_float,
                   help="plan every this many seconds of recording time (default: the simulator's 1 s)")
    p.add_argument("--perceive-every-s", type=_positive_float,
                   help="run the network every this many seconds of recording time (default: the simulator's 1 s)")
    p.add_argument("--pose-tolerance-s", type=float, default=0.1,
                   help="a frame takes the pose interpolated between the samples around it when both lie within "
                        "this time of it, else the nearest one within it; frames with none are skipped and "
                        "counted (default 0.1 s)")
    p.add_argument("--camera-offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="camera position in the robot's body frame (m; default 0 0 0.3, the simulator's camera)")
    p.add_argument("--camera-pitch", type=float, default=0.0, help="camera pitch (rad, positive = down; default 0)")
    p.add_argument("--pixel-stride", type=_positive_int, default=1,
                   help="use every n-th pixel in rows and columns (default 1; 8 = the simulator's ray density "
                        "for a 640 x 480 camera)")
    p.add_argument("--map-bounds", type=float, nargs=4, metavar=("XMIN", "YMIN", "XMAX", "YMAX"),
                   help="x-y extent of the map (m; default: the poses' extent plus the sensor's 5 m range)")
    p.add_argument("--clock", default="header", choices=["header", "log"],
                   help="time of a message: its header stamp (default) or the recording's log time")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier replay in --out")
    p.add_argument("--rerun", metavar="FILE.rrd", help="also write the replay's 3D recording (robot, observed and "
                   "predicted voxels, plans over time) to this file; open it with `rerun FILE.rrd` (optional extra "
                   "viewer)")
    _add_plugin_flag(p)
    if config_flags:  # the simulator's episode and planner settings, as in `agrnav bench` (--episode.* / --planner.*)
        _add_setting_flags(p)
    p.set_defaults(func=_cmd_replay)
