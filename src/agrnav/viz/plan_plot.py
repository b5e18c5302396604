"""Plot of one planned trip: top-down map with ground and air segments in different colours, and the
height profile over time (the figure `agrnav plan` writes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_plan(path: str | Path, occupied_top: np.ndarray, extent_m: tuple[float, float, float, float],
              t_s: np.ndarray, p_m: np.ndarray, start_m, goal_m, title: str = "") -> Path:
    """Write a PNG: left, the x-y occupancy (any obstacle in the column) with the path coloured by mode
    (z < 0.1 m ground, else air); right, z(t). `extent_m` = (x0, x1, y0, y1); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = np.asarray(p_m, dtype=float).reshape(-1, 3)
    t = np.asarray(t_s, dtype=float).reshape(-1)
    ground = p[:, 2] < 0.1
    fig, (ax, az) = plt.subplots(1, 2, figsize=(12, 5.5), gridspec_kw={"width_ratios": [1.1, 1]})
    ax.imshow(np.asarray(occupied_top).T, origin="lower", extent=extent_m, cmap="Greys", vmin=0, vmax=1.5)
    for mask, colour, label in ((ground, "tab:green", "ground"), (~ground, "tab:red", "air")):
        pts = np.where(mask[:, None], p, np.nan)  # NaN breaks the line between segments
        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=2, label=label)
        az.plot(t, np.where(mask, p[:, 2], np.nan), color=colour, lw=2, label=label)
    ax.plot(*np.asarray(start_m)[:2], "bo", label="start")
    ax.plot(*np.asarray(goal_m)[:2], "k*", ms=12, label="goal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "plan (top-down)")
    az.set_xlabel("t (s)")
    az.set_ylabel("z (m)")
    az.axhline(0.1, color="grey", lw=0.5, ls="--")
    az.set_title("height profile")
    az.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
