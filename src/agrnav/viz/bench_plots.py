"""Figures of the navigation benchmark (AGRNav paper, Fig. 5-7 style): paths, bars, heights.

- `plot_episode`: one episode, top-down (obstacles by height, the region the robot never observed
  shaded, the path coloured by mode: driving vs flying) above its height-over-time profile.
- `plot_benchmark`: for each environment and each chosen trial (`trials`, default trial 0;
  `BenchConfig.figure_trials`), the paths of every method on that trial's world and their heights over
  time; bars of success rate, energy and average power with their 95 % intervals (the paper's Table 1
  values drawn as markers, labelled as the paper's).
- `paths_figure`: the path panels of one world. Each panel is sized from the world's bounds (any world,
  a plug-in's included: its x-y box fills the panel at equal scale), side by side for a world taller than
  wide, stacked for a wide one.

matplotlib is imported inside the functions with the Agg backend, so importing this module (and
everything below viz) never needs a display or matplotlib at all.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

GROUND_COLOUR = "#1b9e77"
AIR_COLOUR = "#d95f02"
METHOD_COLOURS = {"fan": "#7570b3", "zhang": "#e7298a", "opnet": "#66a61e", "agrnav": "#e6ab02"}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _draw_world(ax, world, trace=None) -> None:
    from matplotlib.patches import Circle, Rectangle

    from agrnav.world.primitives import Box, Cylinder

    lo, hi = world.bounds_min_m, world.bounds_max_m
    if trace is not None and "known_xy" in trace:
        known = np.asarray(trace["known_xy"], dtype=bool)
        org = np.asarray(trace["grid_origin_m"], dtype=float)
        v = float(trace["grid_voxel_m"])
        ext = (org[0], org[0] + known.shape[0] * v, org[1], org[1] + known.shape[1] * v)
        ax.imshow(np.where(known.T, np.nan, 1.0), origin="lower", extent=ext, cmap="Greys", vmin=0, vmax=3,
                  alpha=0.6, interpolation="nearest", zorder=0)
    for p in world.obstacles:
        if isinstance(p, Box):
            h = p.max_m[2] - max(p.min_m[2], 0.0)
            colour = "#444444" if h >= 2.5 else "#9e9e9e"
            ax.add_patch(Rectangle(p.min_m[:2], p.max_m[0] - p.min_m[0], p.max_m[1] - p.min_m[1], color=colour,
                                   zorder=1))
        elif isinstance(p, Cylinder):
            colour = "#444444" if p.height_m >= 2.5 else "#9e9e9e"
            ax.add_patch(Circle(p.center_xy_m, p.radius_m, color=colour, zorder=1))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.plot(*world.start_m[:2], "k^", ms=8, zorder=4, label="start")
    ax.plot(*world.goal_m[:2], "k*", ms=11, zorder=4, label="goal")


def _draw_path(ax, trace, colour=None, label=None) -> None:
    p = np.asarray(trace["p_m"], dtype=float).reshape(-1, 3)
    if len(p) < 2:
        return
    mode = np.asarray(trace["mode"])
    air = mode[1:] != 0
    segs = np.stack([p[:-1, :2], p[1:, :2]], axis=1)
    from matplotlib.collections import LineCollection

    if colour is None:
        cols = np.where(air[:, None], np.array([[0.85, 0.37, 0.01]]), np.array([[0.11, 0.62, 0.47]]))
        ax.add_collection(LineCollection(segs, colors=cols, linewidths=2.2, zorder=3))
    else:
        widths = np.where(air, 3.2, 1.4)
        ax.add_collection(LineCollection(segs, colors=colour, linewidths=widths, zorder=3, label=label))


def plot_episode(world, trace: dict, path, title: str = "") -> Path:
    """Top-down view and height profile of one episode; returns the PNG path."""
    plt = _plt()
    from matplotlib.lines import Line2D

    fig, (ax, axh) = plt.subplots(2, 1, figsize=(7, 9), gridspec_kw={"height_ratios": [3, 1]})
    _draw_world(ax, world, trace)
    _draw_path(ax, trace)
    ax.legend(handles=[Line2D([], [], color=GROUND_COLOUR, lw=2, label="driving"),
                       Line2D([], [], color=AIR_COLOUR, lw=2, label="flying"),
                       Line2D([], [], color="#9e9e9e", lw=6, label="low obstacle"),
                       Line2D([], [], color="#444444", lw=6, label="tall obstacle"),
                       Line2D([], [], color="#bdbdbd", lw=6, alpha=0.6, label="never observed")],
              loc="upper left", fontsize=7)
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    t = np.asarray(trace["t_s"], dtype=float)
    z = np.asarray(trace["p_m"], dtype=float).reshape(-1, 3)[:, 2]
    axh.plot(t, z, color=AIR_COLOUR)
    axh.fill_between(t, 0, z, color=AIR_COLOUR, alpha=0.2)
    axh.set_xlabel("time (s)")
    axh.set_ylabel("height (m)")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _load_traces(out_dir: Path) -> dict[tuple[str, str, int], dict]:
    traces = {}
    for f in sorted((out_dir / "traces").glob("*.npz")):
        env, method, trial = f.stem.split("__")
        with np.load(f, allow_pickle=False) as z:
            traces[(env, method, int(trial))] = {k: z[k] for k in z.files}
    return traces


#: Scale of a path panel's map (inches per metre), the range its longer side is kept in, and the shortest
#: a side may be (inches): the 20 m room is 5 in wide, the 30 m corridor 7.5 in tall.
PANEL_IN_PER_M = 0.25
PANEL_LONG_IN = (4.0, 9.0)
PANEL_SHORT_MIN_IN = 1.6


def panel_size_in(world) -> tuple[float, float]:
    """(width, height) in inches of the map of one path panel: the world's x-y extent at one scale
    (PANEL_IN_PER_M, the longer side kept within PANEL_LONG_IN); a side shorter than PANEL_SHORT_MIN_IN
    is kept at that, and the view shows the whole box with a margin there."""
    ext = np.asarray(world.bounds_max_m[:2], dtype=float) - np.asarray(world.bounds_min_m[:2], dtype=float)
    long_in = float(np.clip(PANEL_IN_PER_M * ext.max(), *PANEL_LONG_IN))
    w, h = long_in * ext / float(ext.max())
    return max(float(w), PANEL_SHORT_MIN_IN), max(float(h), PANEL_SHORT_MIN_IN)


def paths_figure(world, traces: dict[str, dict], title: str = ""):
    """The matplotlib Figure of the paths of every method (`traces`: method -> trace) on `world`."""
    plt = _plt()
    n = max(1, len(traces))
    w, h = panel_size_in(world)
    stacked = w > 1.5 * h  # a wide world: one panel under the other
    rows, cols = (n, 1) if stacked else (1, n)
    # room for a panel's title and tick labels around its map, and for the figure's title
    fig, axes = plt.subplots(rows, cols, figsize=(cols * (w + 1.0), rows * (h + 0.9) + 0.5), squeeze=False)
    for ax, (m, tr) in zip(axes.reshape(-1), traces.items()):
        _draw_world(ax, world, tr)
        _draw_path(ax, tr)
        ax.set_title(f"{m}: {tr['outcome']}", fontsize=10)
    if title:  # wrapped to the figure's width (a narrow world gives a narrow figure)
        import textwrap

        fig.suptitle(textwrap.fill(title, max(30, int(fig.get_size_inches()[0] / 0.085))), fontsize=10)
    fig.tight_layout()
    return fig


def figure_name(kind: str, env: str, trial: int) -> str:
    """`<kind>_<env>.png` for trial 0 (the names of earlier runs), `<kind>_<env>_trial<N>.png` otherwise."""
    return f"{kind}_{env}.png" if trial == 0 else f"{kind}_{env}_trial{trial}.png"


def plot_benchmark(out_dir, rows: list[dict], summary: dict, trials=(0,)) -> list[Path]:
    """All benchmark figures into out_dir/figures; returns their paths. `summary` is the benchmark's
    (agrnav.bench.report.summarize of the same rows): its entries, in its order, with the paper's
    values under "paper"; passed in so that drawing needs nothing from the benchmark package.

    `trials`: the trials whose paths and heights are drawn, for every environment that has their
    traces (out_dir/traces/<env>__<method>__<trial>.npz); a trial without a trace is left out."""
    from agrnav.world.generators import make_world

    plt = _plt()
    out = Path(out_dir)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    traces = _load_traces(out)
    present = {r["env"] for r in rows}
    ordered = list(dict.fromkeys(e["env"] for e in summary["rows"]))
    envs = [e for e in ordered if e in present] + sorted(present - set(ordered))
    methods = [m for m in METHOD_COLOURS if any(r["method"] == m for r in rows)]
    methods += sorted({r["method"] for r in rows} - set(methods))

    for env in envs:
        for trial in sorted(set(int(t) for t in trials)):
            ts = {m: traces[(env, m, trial)] for m in methods if (env, m, trial) in traces}
            if not ts:
                continue
            seed = int(next(iter(ts.values()))["world_seed"])
            world = make_world(env, seed)
            # top-down paths of every method on the same world
            fig = paths_figure(world, ts, f"{env}, trial {trial}, world seed {seed}: driving (green) and flying "
                                          f"(orange); grey = never observed")
            p = figs / figure_name("paths", env, trial)
            fig.savefig(p, dpi=100)
            plt.close(fig)
            paths.append(p)
            # height over time
            fig, ax = plt.subplots(figsize=(7, 3))
            for m, tr in ts.items():
                z = np.asarray(tr["p_m"]).reshape(-1, 3)[:, 2]
                ax.plot(tr["t_s"], z, label=m, color=METHOD_COLOURS.get(m))
            ax.set_xlabel("time (s)")
            ax.set_ylabel("height (m)")
            ax.set_title(f"height over time, {env}, trial {trial}, world seed {seed}")
            ax.legend(fontsize=8)
            fig.tight_layout()
            p = figs / figure_name("height", env, trial)
            fig.savefig(p, dpi=100)
            plt.close(fig)
            paths.append(p)

    by = {(e["env"], e["method"]): e for e in summary["rows"]}
    panels = [("success_pct", "success (%)", "success_pct"), ("energy_j", "energy (kJ)", None),
              ("avg_power_w", "average power (W)", "avg_power_w")]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    width = 0.8 / max(1, len(methods))
    for ax, (key, label, paper_key) in zip(axes, panels):
        scale = 1e-3 if key == "energy_j" else 1.0
        for j, m in enumerate(methods):
            xs, ys, lo, hi, px, py = [], [], [], [], [], []
            for i, env in enumerate(envs):
                e = by.get((env, m))
                if e is None or e[key] is None:
                    continue
                x = i + (j - (len(methods) - 1) / 2) * width
                y = e[key] * scale
                ci = e[key + "_ci"]
                xs.append(x)
                ys.append(y)
                # max(0, .): a zero-width interval may sit a rounding error on the wrong side of the mean
                lo.append(max(0.0, y - ci[0] * scale) if ci[0] is not None else 0.0)
                hi.append(max(0.0, ci[1] * scale - y) if ci[1] is not None else 0.0)
                paper = e.get("paper")
                if paper_key and paper:
                    px.append(x)
                    py.append(paper[paper_key])
            ax.bar(xs, ys, width * 0.95, yerr=[lo, hi], capsize=3, color=METHOD_COLOURS.get(m), label=m)
            if px:
                ax.plot(px, py, "kD", ms=5, mfc="none", label="paper (Table 1)" if j == 0 else None)
        ax.set_xticks(range(len(envs)), envs)
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.suptitle("ours: mean with 95 % interval; hollow diamonds: the paper's Table 1")
    fig.tight_layout()
    p = figs / "bars.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)
    return paths
