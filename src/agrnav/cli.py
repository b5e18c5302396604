"""The one `agrnav` command. Each subcommand is a thin wrapper over a library function.

Heavy modules (torch, numba-compiled kernels, matplotlib) are imported inside the handlers so
that `agrnav --help` answers at once.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

from agrnav import __version__
from agrnav.config import field_flag_values
from agrnav.errors import AgrnavError, BadArgumentError


def _whole(text: str, least: int) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, found {text!r}") from None
    if n < least:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {least}, found {n}")
    return n


def _positive_int(text: str) -> int:
    return _whole(text, 1)


def _nonnegative_int(text: str) -> int:
    return _whole(text, 0)


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, found {text}")
    return v


def _csv_list(text: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list, found {text!r}")
    return items


def _trial_list(text: str) -> list[int]:
    """'0,5' -> [0, 5] (whole numbers >= 0)."""
    return [_nonnegative_int(t) for t in _csv_list(text)]


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, default=str))


def _add_plugin_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plugin", action="append", metavar="FILE.py|MODULE",
                   help="import this .py file or dotted module first, so its register_world / register_method / "
                        "register_model calls take effect (repeatable)")


def _load_plugins(args) -> None:
    from agrnav.plugins import load_plugins

    load_plugins(args.plugin or ())


# ----- agrnav data synth -----------------------------------------------------------------------
def _cmd_data_synth(args) -> int:
    from tqdm import tqdm

    from agrnav.datasets.synthetic import generate_dataset

    with tqdm(total=args.frames, desc="synth frames", unit="frame") as bar:
        out = generate_dataset(args.out, frames=args.frames, grid=tuple(args.grid), voxel_m=args.voxel_m,
                               seed=args.seed, progress=lambda n=1: bar.update(n), overwrite=args.overwrite)
    print(f"wrote {args.frames} frames; index: {out}")
    return 0


# ----- agrnav data loop ------------------------------------------------------------------------
def _cmd_data_loop(args) -> int:
    _load_plugins(args)
    from tqdm import tqdm

    from agrnav.sim.loop_data import LoopDataConfig, episode_specs, generate_loop_dataset
    from agrnav.sim.methods import limit_threads

    cfg = LoopDataConfig(worlds=tuple(args.worlds), methods=tuple(args.methods), train_episodes=args.train_episodes,
                         valid_episodes=args.valid_episodes, test_episodes=args.test_episodes, seed=args.seed,
                         every=args.every, checkpoints_dir=args.checkpoints, fine_voxel_m=args.fine_voxel)
    limit_threads(1)
    frames = [0]
    with tqdm(total=len(episode_specs(cfg)), desc="loop episodes", unit="episode") as bar:
        def progress(spec, n) -> None:
            frames[0] += n
            bar.update(1)

        out = generate_loop_dataset(args.out, cfg, resume=args.resume, progress=progress)
    print(f"wrote {frames[0]} frames in this run; index: {out}")
    return 0


# ----- agrnav ssc ... ----------------------------------------------------------------------------
def _sequences_or_split(args):
    return {"sequences": args.sequences} if args.sequences else {"split": args.split}


def _cmd_ssc_evaluate(args) -> int:
    if (args.predictions is None) == (args.checkpoint is None):
        raise BadArgumentError("agrnav ssc evaluate: expected exactly one of --predictions DIR or --checkpoint "
                               f"CKPT, found predictions={args.predictions!r} checkpoint={args.checkpoint!r}")
    from agrnav.training.evaluate import format_metrics_table

    if args.predictions is not None:
        from agrnav.training.evaluate import evaluate_prediction_files

        result = evaluate_prediction_files(args.data, args.predictions, shape=tuple(args.grid),
                                           floor_layers=args.floor_layers, **_sequences_or_split(args))
    else:
        from agrnav.training.evaluate_checkpoint import evaluate_checkpoint

        result = evaluate_checkpoint(args.checkpoint, args.data, write_predictions_to=args.write_predictions,
                                     floor_layers=args.floor_layers, **_sequences_or_split(args))
    if args.json == "-":  # the JSON alone on standard output (for pipes), the table goes to stderr
        print(format_metrics_table(result), file=sys.stderr)
    else:
        print(format_metrics_table(result))
    _write_json(args.json, result)
    return 0


def _write_json(where: str | None, obj) -> None:
    """`--json FILE` writes FILE (and says so); `--json -` writes the JSON to standard output."""
    if not where:
        return
    text = json.dumps(obj, indent=2, default=float)
    if where == "-":
        sys.stdout.write(text + "\n")
        return
    Path(where).parent.mkdir(parents=True, exist_ok=True)
    Path(where).write_text(text)
    print(f"wrote {where}")


def _cmd_ssc_train(args) -> int:
    from agrnav.training.train import load_train_config, train

    # the generated --train.FIELD flags and --override KEY=VALUE are one path (agrnav.config.parse_field_text);
    # the flags come after the overrides, so a flag wins
    flags = [f"{k.split('.', 1)[1]}={v}" for k, v in field_flag_values(args).items() if k.startswith("train.")]
    cfg = load_train_config(args.config, overrides=[*(args.override or []), *flags], resume=args.resume)
    out = train(cfg)
    if int(os.environ.get("RANK", "0")) == 0:  # under torchrun, one line, not one per rank
        print(f"training finished; checkpoints in {out}")
    return 0


def _cmd_ssc_train_fine(args) -> int:
    from agrnav.config import apply_fields, field_flag_values
    from agrnav.training.fine_config import FineTrainConfig
    from agrnav.training.train_fine import train_fine

    cfg = apply_fields(FineTrainConfig(), field_flag_values(args), "fine")
    for name in ("base", "data_root"):
        if not getattr(cfg, name):
            raise BadArgumentError(f"--fine.{name.replace('_', '-')}: expected a folder, found none given")
    out = train_fine(cfg, resume=args.resume)
    print(f"fine head trained; checkpoints in {out}/best (copy it to {cfg.base}/fine to use it)")
    return 0


def _cmd_ssc_speed(args) -> int:
    from agrnav.training import speed

    models = args.compare or [args.model]
    dtypes = list(dict.fromkeys(args.dtype))
    if len(dtypes) > 1 and len(models) > 1:
        raise BadArgumentError(f"--dtype with --compare: expected one precision for several models or one model "
                               f"in several precisions, found models {models} and dtypes {dtypes}")
    if len(dtypes) > 1:
        results = speed.compare_dtypes(models[0], grid=tuple(args.grid), dtypes=dtypes, device=args.device,
                                       batch=args.batch, warmup=args.warmup, iters=args.iters,
                                       in_channels=args.in_channels)
    else:
        results = speed.compare(models, grid=tuple(args.grid), device=args.device, dtype=dtypes[0],
                                batch=args.batch, warmup=args.warmup, iters=args.iters, in_channels=args.in_channels)
    print(format_speed_table(results), file=sys.stderr if args.json == "-" else sys.stdout)
    _write_json(args.json, results)
    return 0


def format_speed_table(results: dict[str, dict]) -> str:
    """One row per model: latency (median, p90), FPS, parameters, GMACs, peak memory, ratio to the first."""
    first = next(iter(results.values()))
    head = (f"grid {first['grid']} batch {first['batch']} device {first['device']} threads {first['threads']}")
    lines = [head, f"{'model':<16}{'dtype':<6}{'median ms':>11}{'p90 ms':>10}{'FPS':>9}{'params':>11}{'GMACs':>8}"
             f"{'peak MiB':>10}{'ratio':>7}"]
    for r in results.values():
        lines.append(f"{r['model']:<16}{r['dtype']:<6}{r['median_ms']:>11.2f}{r['p90_ms']:>10.2f}{r['fps']:>9.2f}{r['params']:>11,}"
                     f"{r['macs'] / 1e9:>8.2f}{r['peak_mem_bytes'] / 2**20:>10.1f}{r['ratio']:>7.3f}")
    return "\n".join(lines)


def _cmd_ssc_export(args) -> int:
    from agrnav.perception import load_checkpoint
    from agrnav.training.export import export_onnx, onnx_max_abs_diff

    grid = tuple(args.grid) if args.grid else None
    out = export_onnx(args.checkpoint, grid, args.out, opset=args.opset)
    model, _ = load_checkpoint(args.checkpoint)
    print(f"wrote {out}; max |onnxruntime - torch| logit difference: {onnx_max_abs_diff(out, model):.2e}")
    return 0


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
    from agrnav.replay import ReplaySettings, replay

    given = [n for n in ("fx", "fy", "cx", "cy") if getattr(args, n) is not None]
    if given and len(given) < 4:
        missing = [f"--{n}" for n in ("fx", "fy", "cx", "cy") if getattr(args, n) is None]
        raise BadArgumentError(f"intrinsics: expected all of --fx --fy --cx --cy (or --camera-info-topic), found "
                               f"{missing} missing")
    settings = ReplaySettings(
        bag=args.bag, depth_topic=args.depth_topic, odom_topic=args.odom_topic, goal_m=tuple(args.goal),
        out_dir=args.out, camera_info_topic=args.camera_info_topic,
        intrinsics=(args.fx, args.fy, args.cx, args.cy) if given else None, method=args.method,
        checkpoints_dir=args.checkpoints, perception_dtype=args.perception_dtype, every=args.every,
        max_frames=args.max_frames, plan_every_s=args.plan_every_s, perceive_every_s=args.perceive_every_s,
        pose_tolerance_s=args.pose_tolerance_s, camera_offset_m=tuple(args.camera_offset) if args.camera_offset
        else None, camera_pitch_rad=args.camera_pitch, pixel_stride=args.pixel_stride,
        map_bounds_m=tuple(args.map_bounds) if args.map_bounds else None, clock=args.clock, overwrite=args.overwrite,
        rerun=args.rerun)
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


# ----- agrnav plan / bench / demo ----------------------------------------------------------------
def _cmd_plan(args) -> int:
    from agrnav.bench.plan_demo import plan_world

    summary = plan_world(args.world, seed=args.seed, method=args.method, observed_only=args.observed_only,
                         out_dir=args.out)
    _print_json(summary)
    return 0


def _cmd_bench(args) -> int:
    from agrnav.bench.navigation import bench_config_from_args, run_benchmark

    values = {f.name: getattr(args, f.name) for f in _bench_flag_fields()}
    cfg = bench_config_from_args(config_file=args.config, fields=field_flag_values(args), plugins=args.plugin,
                                 **values)
    out = run_benchmark(cfg, progress=True)
    summary = Path(out) / "summary.md"
    if summary.is_file():
        print(summary.read_text())
    print(f"results in {out}")
    return 0


def _cmd_figures(args) -> int:
    from agrnav.bench.figures import redraw_figures

    paths = redraw_figures(args.run_dir, trials=args.trials)
    _print_json({"figures": [str(p) for p in paths]})
    return 0


def _cmd_demo(args) -> int:
    from agrnav.bench.figures import demo

    _load_plugins(args)
    summary = demo(args.out, seed=args.seed, env=args.env, method=args.method, rerun=args.rerun)
    _print_json(summary)
    return 0


def _cmd_list(args) -> int:
    _load_plugins(args)
    from agrnav.world.generators import world_names

    print("worlds:  ", ", ".join(world_names()))
    try:
        from agrnav.sim.methods import method_names

        print("methods: ", ", ".join(method_names()))
    except ImportError:
        pass
    try:
        from agrnav.perception import model_names

        print("models:  ", ", ".join(model_names()))
    except ImportError:
        pass
    return 0


def _add_data_commands(sub) -> None:
    """`agrnav data synth | loop`."""
    data = sub.add_parser("data", help="datasets").add_subparsers(dest="data_command", metavar="SUBCOMMAND")
    p = data.add_parser("synth", help="generate a synthetic scene-completion dataset in SemanticKITTI format")
    p.add_argument("--out", required=True, help="output root (sequences/NN/voxels/ and index.json go here)")
    p.add_argument("--frames", type=_positive_int, default=100, help="number of frames (default 100)")
    p.add_argument("--grid", type=_positive_int, nargs=3, default=[64, 64, 16], metavar=("X", "Y", "Z"),
                   help="grid shape in voxels (default 64 64 16)")
    p.add_argument("--voxel-m", type=_positive_float, default=0.2, help="voxel size in metres (default 0.2)")
    p.add_argument("--seed", type=int, default=0, help="dataset seed (frames use disjoint world seeds)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset in --out")
    p.set_defaults(func=_cmd_data_synth)
    p = data.add_parser("loop", help="scene-completion frames recorded in closed-loop episodes (what the network "
                                     "is given in the loop), in SemanticKITTI format")
    p.add_argument("--out", required=True, help="output root (sequences/NN/voxels/ and index.json go here)")
    p.add_argument("--worlds", type=_csv_list, default=["square_room", "corridor"],
                   help="comma-separated world names (default square_room,corridor)")
    p.add_argument("--methods", type=_csv_list, default=["zhang", "agrnav"],
                   help="comma-separated methods whose episodes are recorded (default zhang,agrnav)")
    p.add_argument("--train-episodes", type=_nonnegative_int, default=20,
                   help="training episodes per world and method (sequence 00; default 20)")
    p.add_argument("--valid-episodes", type=_nonnegative_int, default=2,
                   help="validation episodes per world and method (sequence 08; default 2)")
    p.add_argument("--test-episodes", type=_nonnegative_int, default=0,
                   help="held-out test episodes per world and method (sequence 11; default 0)")
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="offset of the world seeds in each seed band")
    p.add_argument("--every", type=_positive_int, default=1, help="keep every n-th perception call (default 1)")
    p.add_argument("--checkpoints", default=None,
                   help="folder holding <model>/ checkpoints for the methods' networks (default: the shipped ones)")
    p.add_argument("--fine-voxel", type=float, default=None, metavar="M",
                   help="also write each window on this finer lattice into sequences/NN/voxels_fine/ (0.1 = the "
                        "map's voxels: training data of the fine head, `agrnav ssc train-fine`)")
    p.add_argument("--resume", action="store_true", help="continue a stopped run in --out (same settings)")
    _add_plugin_flag(p)
    p.set_defaults(func=_cmd_data_loop)



def _add_ssc_commands(sub, config_flags: bool = True) -> None:
    """`agrnav ssc evaluate | train | train-fine | speed | export`."""
    ssc = sub.add_parser("ssc", help="semantic scene completion: train, evaluate, speed, export")
    ssc_sub = ssc.add_subparsers(dest="ssc_command", metavar="SUBCOMMAND")
    p = ssc_sub.add_parser("evaluate", help="scene-completion metrics of prediction files or of a checkpoint")
    p.add_argument("--data", required=True, help="dataset root holding sequences/NN/voxels/")
    p.add_argument("--predictions", help="root holding sequences/NN/predictions/*.label")
    p.add_argument("--checkpoint", help="checkpoint folder (model.safetensors + config.yaml) to run instead")
    p.add_argument("--write-predictions", help="with --checkpoint: also write prediction files under this root")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--split", default="valid", choices=["train", "valid", "test"], help="standard split")
    g.add_argument("--sequences", nargs="+", help="explicit sequence folders, e.g. 08 or 00 01")
    p.add_argument("--grid", type=_positive_int, nargs=3, default=[256, 256, 32], metavar=("X", "Y", "Z"),
                   help="grid shape of the files (default 256 256 32)")
    p.add_argument("--floor-layers", type=_nonnegative_int, default=0,
                   help="bottom z layers left out of the headline scores (1 for the simulator's window, whose "
                        "layer 0 is the floor slab; 0 for SemanticKITTI)")
    p.add_argument("--json", help="write the metrics as JSON to this file (- = standard output)")
    p.set_defaults(func=_cmd_ssc_evaluate)

    p = ssc_sub.add_parser("train", help="train a scene-completion network from a YAML config or preset")
    p.add_argument("--config", required=True, help="YAML file, or a preset name: semantic_kitti, synthetic, tiny")
    p.add_argument("--override", nargs="*", metavar="KEY=VALUE", help="override config fields, e.g. epochs=2")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint in out_dir")
    if config_flags:  # every TrainConfig field as --train.FIELD (building them imports torch: only for this command)
        from agrnav.config import add_field_flags
        from agrnav.training.train import TrainConfig

        add_field_flags(p, TrainConfig, "train")
    p.set_defaults(func=_cmd_ssc_train)

    p = ssc_sub.add_parser("train-fine", help="train the fine occupancy head (predictions at the map's 0.1 m) on a "
                                              "frozen 2-channel network, from `agrnav data loop --fine-voxel 0.1` data")
    p.add_argument("--resume", action="store_true", help="continue from last/ in the output folder")
    from agrnav.config import add_field_flags
    from agrnav.training.fine_config import FineTrainConfig

    add_field_flags(p, FineTrainConfig, "fine")
    p.set_defaults(func=_cmd_ssc_train_fine)

    p = ssc_sub.add_parser("speed", help="latency, FPS, parameters, MACs and peak memory of models")
    p.add_argument("--model", default="sconet", help="registered model name")
    p.add_argument("--compare", type=_csv_list, help="several models timed in one process, e.g. sconet,lmscnet_ss")
    p.add_argument("--grid", type=_positive_int, nargs=3, default=[256, 256, 32], metavar=("X", "Y", "Z"))
    p.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    p.add_argument("--dtype", nargs="+", default=["fp32"], choices=["fp32", "fp16", "bf16"],
                   help="precision; several (e.g. fp32 bf16) time one model in each, interleaved in one process")
    p.add_argument("--batch", type=_positive_int, default=1)
    p.add_argument("--in-channels", type=int, default=1, choices=[1, 2],
                   help="input channels (1: occupancy, the paper's form; 2: occupancy + observed free)")
    p.add_argument("--warmup", type=_positive_int, default=3)
    p.add_argument("--iters", type=_positive_int, default=10)
    p.add_argument("--json", help="also write the figures as JSON to this file (- = standard output)")
    p.set_defaults(func=_cmd_ssc_speed)

    p = ssc_sub.add_parser("export", help="export a checkpoint to ONNX (for TensorRT on a Jetson)")
    p.add_argument("--checkpoint", required=True, help="checkpoint folder")
    p.add_argument("--format", default="onnx", choices=["onnx"])
    p.add_argument("--grid", type=_positive_int, nargs=3, metavar=("X", "Y", "Z"),
                   help="input grid (default: the checkpoint's grid)")
    p.add_argument("--out", required=True, help="output .onnx path")
    p.add_argument("--opset", type=_positive_int, default=17)
    p.set_defaults(func=_cmd_ssc_export)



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



def _add_replay_command(sub) -> None:
    """`agrnav replay`."""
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
    p.set_defaults(func=_cmd_replay)



def _add_plan_command(sub) -> None:
    """`agrnav plan`."""
    p = sub.add_parser("plan", help="map a world from a few camera frames, plan start -> goal, write PNG + JSON")
    p.add_argument("--world", default="square_room", help="registered world (agrnav list)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", default="agrnav",
                   help="registered method whose planner plans (agrnav list; the benchmark's planner, no network)")
    p.add_argument("--observed-only", action="store_true",
                   help="plan on the map built from camera frames (default: the full voxelised world)")
    p.add_argument("--out", default="out/plan", help="output folder (default out/plan)")
    p.set_defaults(func=_cmd_plan)



#: BenchConfig fields whose flag keeps the shorter name it always had (the long one works too).
_BENCH_FLAG_ALIASES = {"out_dir": "--out", "checkpoints_dir": "--checkpoints"}
#: BenchConfig fields that are not top-level flags: nested settings (their own --episode.* / --planner.* flags)
#: and the plug-ins (--plugin, shared with the other commands).
_BENCH_NOT_FLAGS = ("episode", "planner", "plugins")


def _bench_flag_fields() -> list:
    from agrnav.bench.bench_config import BenchConfig

    return [f for f in dataclasses.fields(BenchConfig) if f.name not in _BENCH_NOT_FLAGS]


def _add_bench_flags(p: argparse.ArgumentParser) -> None:
    """One flag per top-level BenchConfig field, generated from the dataclass (its help text and default; lists
    comma-separated, booleans as switches), so that the command line and the YAML config cannot drift apart."""
    import typing

    from agrnav.bench.bench_config import BenchConfig

    hints = typing.get_type_hints(BenchConfig)
    for f in _bench_flag_fields():
        tp, names = hints[f.name], [f"--{f.name.replace('_', '-')}"]
        if f.name in _BENCH_FLAG_ALIASES:
            names.insert(0, _BENCH_FLAG_ALIASES[f.name])
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        kw: dict = {"dest": f.name, "default": None, "help": f"{f.metadata.get('help', '')} (default {default!r})"}
        args = typing.get_args(tp)
        if tp is bool:
            kw["action"] = "store_true" if default is False else argparse.BooleanOptionalAction
        elif typing.get_origin(tp) is typing.Literal:  # checked by BenchConfig's validate, the one rule
            kw["metavar"] = "|".join(args)
        elif typing.get_origin(tp) is tuple:
            kw.update(type=_trial_list if args[0] is int else _csv_list, metavar="A,B")
        elif tp is int:
            kw["type"] = int
        elif tp is float:
            kw["type"] = float
        p.add_argument(*names, **kw)


def _add_run_commands(sub, config_flags: bool = True) -> None:
    """`agrnav bench`, `figures`, `demo`, `list`; `config_flags` as in `build_parser`."""
    p = sub.add_parser("bench", help="the navigation benchmark (the paper's Table 1)")
    if config_flags:
        _add_bench_flags(p)
    p.add_argument("--config", help="YAML BenchConfig; command-line flags override it")
    _add_plugin_flag(p)  # BenchConfig.plugins: loaded here and in every worker
    if config_flags:  # every episode and planner setting as a flag, generated from the dataclasses
        from agrnav.config import add_field_flags
        from agrnav.planning.planner import PlannerConfig
        from agrnav.sim.episode_config import EpisodeConfig

        add_field_flags(p, EpisodeConfig, "episode")
        add_field_flags(p, PlannerConfig, "planner")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("figures", help="draw a benchmark run's figures again from its saved traces, for chosen trials")
    p.add_argument("run_dir", help="the run folder (results.jsonl, config.yaml, traces/)")
    p.add_argument("--trials", type=_trial_list, metavar="N,M",
                   help="trials to draw (default: the run's figure_trials); each needs a saved trace")
    p.set_defaults(func=_cmd_figures)

    p = sub.add_parser("demo", help="one AGRNav episode in the square room: a figure and a short summary")
    p.add_argument("--out", default="out/demo")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env", default="square_room", help="registered world (default square_room)")
    p.add_argument("--method", default="agrnav", help="registered method (default agrnav)")
    p.add_argument("--rerun", metavar="FILE.rrd", help="also write the episode's 3D recording (world, maps, "
                   "predictions, ESDF slice, plans, robot over sim time) to this file; open it with `rerun FILE.rrd` "
                   "(optional extra viewer)")
    _add_plugin_flag(p)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("list", help="registered worlds, methods and models")
    _add_plugin_flag(p)
    p.set_defaults(func=_cmd_list)



def build_parser(config_flags: bool = True) -> argparse.ArgumentParser:
    """The `agrnav` parser; `config_flags=False` leaves out the generated setting flags of `agrnav bench`
    (~100; building them imports the planner) and `agrnav ssc train` (building them imports torch), for a
    command line that is neither."""
    parser = argparse.ArgumentParser(prog="agrnav", description="Air-ground robot navigation in occlusion-prone "
                                     "places: scene completion, map update, planning, benchmark.")
    parser.add_argument("--version", action="version", version=f"agrnav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_data_commands(sub)
    _add_ssc_commands(sub, config_flags)
    _add_predict_command(sub)
    _add_replay_command(sub)
    _add_plan_command(sub)
    _add_run_commands(sub, config_flags)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(config_flags=argv[:1] == ["bench"] or argv[:2] == ["ssc", "train"])
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        # `agrnav`, `agrnav data`, `agrnav ssc`: show the help of the level reached.
        name = args.command
        if name is None:
            parser.print_help()
        else:
            parser.parse_args([name, "--help"])
        return 0
    try:
        return int(args.func(args) or 0)
    except AgrnavError as e:
        print(f"agrnav: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `agrnav list | head`: the reader left; quiet, as other command-line tools are
        # stdout is gone: point it at devnull so the interpreter's final flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
