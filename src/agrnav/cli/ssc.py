"""`agrnav ssc evaluate | train | train-fine | speed | export`: the scene-completion networks' commands."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from agrnav.cli.common import _csv_list, _nonnegative_int, _positive_int
from agrnav.config import field_flag_values
from agrnav.errors import BadArgumentError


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
