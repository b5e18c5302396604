"""`agrnav data synth | loop`: the synthetic dataset and the closed-loop frames, in SemanticKITTI format."""

from __future__ import annotations

from agrnav.cli.common import (
    _add_plugin_flag,
    _add_setting_flags,
    _csv_list,
    _load_plugins,
    _nonnegative_int,
    _positive_float,
    _positive_int,
)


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

    from agrnav.config import apply_fields, field_flag_values
    from agrnav.sim.episode_config import EpisodeConfig
    from agrnav.sim.loop_data import LoopDataConfig, episode_specs, generate_loop_dataset
    from agrnav.sim.methods import limit_threads, planner_from_fields

    cfg = LoopDataConfig(worlds=tuple(args.worlds), methods=tuple(args.methods), train_episodes=args.train_episodes,
                         valid_episodes=args.valid_episodes, test_episodes=args.test_episodes, seed=args.seed,
                         every=args.every, checkpoints_dir=args.checkpoints, fine_voxel_m=args.fine_voxel)
    fields = field_flag_values(args)
    episode_cfg = apply_fields(EpisodeConfig(), fields, "episode")
    planner_cfg = planner_from_fields(fields)  # None: the simulator's
    limit_threads(1)
    frames = [0]
    with tqdm(total=len(episode_specs(cfg)), desc="loop episodes", unit="episode") as bar:
        def progress(spec, n) -> None:
            frames[0] += n
            bar.update(1)

        out = generate_loop_dataset(args.out, cfg, resume=args.resume, progress=progress, episode_cfg=episode_cfg,
                                    planner_cfg=planner_cfg)
    print(f"wrote {frames[0]} frames in this run; index: {out}")
    return 0


def _add_data_commands(sub, config_flags: bool = True) -> None:
    """`agrnav data synth | loop`; `config_flags` as in `build_parser`."""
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
    if config_flags:  # the episodes' and planner's settings as in `agrnav bench` (--episode.* / --planner.*)
        _add_setting_flags(p)
    p.set_defaults(func=_cmd_data_loop)
