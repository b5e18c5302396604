"""Benchmark figures for any world (panels sized from its bounds) and for chosen trials."""

import functools
import json

import numpy as np
import pytest

from agrnav.bench.figures import redraw_figures, traced_trials
from agrnav.bench.navigation import (
    BenchConfig,
    bench_config_from_args,
    run_benchmark,
    run_trial,
)
from agrnav.cli import main
from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.viz.bench_plots import paths_figure
from agrnav.world.generators import make_world, perimeter, register_world
from agrnav.world.primitives import CLS_BUILDING, CLS_CAR, CLS_ROAD, Box, GroundPatch
from agrnav.world.world import World

LO, HI = (100.0, -4.0, 0.0), (140.0, 4.0, 3.0)  # 40 x 8 m, far from the origin


@register_world("figure_strip")
def figure_strip(rng):
    """A plug-in-like world: 40 x 8 m at x = 100..140, a few cars where the seed puts them."""
    prims = [GroundPatch(LO[:2], HI[:2], CLS_ROAD), *perimeter(LO[:2], HI[:2], 0.2, 3.0)]
    for x in rng.uniform(106.0, 134.0, 4):
        y = float(rng.choice([-2.5, 2.5]))
        prims.append(Box((x, y - 0.6, 0.0), (x + 1.5, y + 0.6, 1.0), CLS_CAR))
    return {"bounds_min_m": LO, "bounds_max_m": HI, "primitives": tuple(prims),
            "start_m": (102.0, 0.0, 0.0), "goal_m": (138.0, 0.0, 0.0)}


def _trace(world, n=40):
    """A straight drive start -> goal with a hop in the middle (what a traced episode gives the figures)."""
    s, g = np.asarray(world.start_m), np.asarray(world.goal_m)
    p = s + np.linspace(0, 1, n)[:, None] * (g - s)
    p[n // 3: n // 2, 2] = 1.2
    voxel = 0.5
    shape = np.ceil((np.asarray(world.bounds_max_m[:2]) - world.bounds_min_m[:2]) / voxel).astype(int)
    known = np.zeros(shape, dtype=bool)
    known[: shape[0] // 2] = True
    return {"t_s": np.arange(n) * 0.1, "p_m": p, "mode": (p[:, 2] > 0.1).astype(np.uint8) * 2, "known_xy": known,
            "grid_origin_m": np.asarray(world.bounds_min_m, float), "grid_voxel_m": np.array(voxel),
            "world_seed": np.array(world.seed), "outcome": np.array("success")}


def trace_execute(spec):
    world = make_world(spec.env, spec.world_seed)
    row = {"outcome": "success", "time_s": 10.0 + spec.trial, "path_length_m": 36.0, "avg_power_w": 300.0,
           "energy_j": 3000.0, "air_time_s": 1.0}
    return row, (_trace(world) if spec.want_trace else None)


def _drawn(fig):
    fig.canvas.draw()
    return [(ax, ax.get_window_extent()) for ax in fig.axes]


@pytest.mark.parametrize("lo, hi, stacked", [(LO, HI, True), ((-2.0, 10.0, 0.0), (2.0, 40.0, 5.0), False),
                                             ((-10.0, -10.0, 0.0), (10.0, 10.0, 5.0), False)])
def test_a_panel_covers_the_world_at_equal_scale(lo, hi, stacked):
    import matplotlib.pyplot as plt

    floor = GroundPatch(lo[:2], hi[:2], CLS_ROAD)
    box = Box((lo[0] + 1.0, lo[1] + 1.0, 0.0), (lo[0] + 1.8, lo[1] + 1.8, 1.0), CLS_BUILDING)
    start = (lo[0] + 0.5 * (hi[0] - lo[0]) * 0.2, 0.5 * (lo[1] + hi[1]), 0.0)
    goal = (hi[0] - 0.5, 0.5 * (lo[1] + hi[1]), 0.0)
    world = World("w", 0, lo, hi, (floor, box), start, goal)
    fig = paths_figure(world, {"a": _trace(world), "b": _trace(world)})
    fw, fh = fig.get_size_inches() * fig.dpi
    for ax, box_px in _drawn(fig):
        assert ax.get_xlim() == pytest.approx((lo[0], hi[0])) and ax.get_ylim() == pytest.approx((lo[1], hi[1]))
        # the map is drawn at one scale: its pixel box has the world's aspect
        assert box_px.width / box_px.height == pytest.approx((hi[0] - lo[0]) / (hi[1] - lo[1]), rel=0.03)
        # and it fills its panel along the world's long side: the whole width when stacked, else the height
        assert (box_px.width / fw if stacked else box_px.height / fh) > 0.7
    plt.close(fig)


def test_chosen_trials_are_traced_drawn_and_redrawn(tmp_path, capsys):
    cfg = BenchConfig(envs=("figure_strip",), methods=("zhang", "agrnav"), trials=6, seed=0, workers=1,
                      out_dir=str(tmp_path / "run"), trace_trials=0, figure_trials=(5, 0))
    out = run_benchmark(cfg, trial_fn=functools.partial(run_trial, execute=trace_execute))
    assert traced_trials(out) == {"figure_strip": [0, 5]}
    first, fifth = out / "figures" / "paths_figure_strip.png", out / "figures" / "paths_figure_strip_trial5.png"
    assert first.is_file() and fifth.is_file() and (out / "figures" / "height_figure_strip_trial5.png").is_file()
    assert first.read_bytes() != fifth.read_bytes()  # another world (seed 5), another figure
    assert not (out / "figures" / "paths_figure_strip_trial1.png").exists()
    # drawn again from the folder, by the CLI as well
    drawn = fifth.read_bytes()
    fifth.unlink()
    assert main(["figures", str(out), "--trials", "5"]) == 0
    assert str(fifth) in json.loads(capsys.readouterr().out)["figures"]
    assert fifth.read_bytes() == drawn
    with pytest.raises(BadArgumentError, match=r"\[0, 5\].*found \[3\]"):
        redraw_figures(out, trials=[3])
    with pytest.raises(BadInputFileError, match="results.jsonl"):
        redraw_figures(tmp_path / "nothing_here")
    # a folder that a live benchmark is writing is refused, a stale lock taken over
    import subprocess
    import sys

    writer = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(writer.pid))
        with pytest.raises(BadArgumentError, match="no other run writing"):
            redraw_figures(out, trials=[5])
    finally:
        writer.kill()
        writer.wait()
    (out / ".lock").write_text("999999999")
    assert redraw_figures(out, trials=[5]) and not (out / ".lock").exists()


def test_figure_trials_from_the_command_line_are_checked():
    cfg = bench_config_from_args(envs=["figure_strip"], methods=["zhang"], trials=6, figure_trials=[5, 0, 5])
    assert cfg.figure_trials == (0, 5)
    with pytest.raises(BadArgumentError, match=r"figure_trials: expected .* 0\.\.5 .* found \(7,\)"):
        bench_config_from_args(envs=["figure_strip"], methods=["zhang"], trials=6, figure_trials=[7])
