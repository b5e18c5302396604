import numpy as np

from agrnav.viz.bench_plots import plot_benchmark, plot_episode
from agrnav.world.generators import make_world


def _trace(world, air=True):
    n = 60
    x = np.linspace(world.start_m[0], world.goal_m[0], n)
    y = np.linspace(world.start_m[1], world.goal_m[1], n)
    z = np.where((np.arange(n) > 20) & (np.arange(n) < 40) & air, 1.5, 0.0)
    known = np.zeros((200, 200), bool)
    known[:100] = True
    return {"t_s": np.arange(n) * 0.1, "p_m": np.stack([x, y, z], 1), "mode": (z > 0.1).astype(np.uint8) * 2,
            "known_xy": known, "grid_origin_m": np.array([-10.0, -10.0, 0.0]), "grid_voxel_m": np.array(0.1),
            "world_seed": np.array(world.seed), "outcome": np.array("success")}


def _has_colour(png, rgb, tol=0.08):
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    return bool(np.any(np.all(np.abs(img - np.asarray(rgb)) < tol, axis=-1)))


def test_episode_figure_shows_ground_and_air_segments(tmp_path):
    w = make_world("square_room", 3)
    p = plot_episode(w, _trace(w), tmp_path / "ep.png", title="t")
    assert p.is_file() and p.stat().st_size > 10_000
    assert _has_colour(p, (0.11, 0.62, 0.47)) and _has_colour(p, (0.85, 0.37, 0.01))


def test_benchmark_figures(tmp_path):
    w = make_world("square_room", 3)
    (tmp_path / "traces").mkdir()
    rows = []
    for m in ("fan", "agrnav"):
        np.savez_compressed(tmp_path / "traces" / f"square_room__{m}__0000.npz", **_trace(w, air=m == "fan"))
        for i in range(3):
            rows.append({"env": "square_room", "method": m, "trial": i, "seed": 3 + i, "outcome": "success",
                         "time_s": 10.0 + i, "path_length_m": 20.0, "avg_power_w": 400.0 + 10 * i,
                         "energy_j": 4000.0 + i, "air_time_s": 1.0})
    from agrnav.bench.report import summarize

    paths = plot_benchmark(tmp_path, rows, summarize(rows))
    names = {p.name for p in paths}
    assert names == {"paths_square_room.png", "height_square_room.png", "bars.png"}
    assert all(p.stat().st_size > 5_000 for p in paths)
