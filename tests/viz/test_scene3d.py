"""The matplotlib 3D picture shows, at a chosen time, what the Rerun recording holds then."""

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.mapping.snapshots import replay
from agrnav.viz.palette import AIR_RGB, class_rgb
from agrnav.viz.scene3d import plot_scene_3d, scene_at


def test_the_scene_at_a_time_is_the_latest_snapshot_plan_and_path(episode):
    _, r = episode
    tr = r.trace
    obs = [g.copy() for _, g in replay(tr, "obs_")]
    k = 1  # early: the map grows after it
    t = float(tr["obs_t_s"][k]) + 0.01  # just after snapshot k: k is the latest
    s = scene_at(tr, t)
    assert len(s["observed_ijk"]) == int(obs[k].sum()) != int(obs[-1].sum())
    assert obs[k][tuple(s["observed_ijk"].T)].all()
    j = int(np.searchsorted(tr["plan_t_s"], t, side="right")) - 1
    a, b = tr["plan_start"][j:j + 2]
    np.testing.assert_array_equal(s["plan_p_m"], tr["plan_p_m"][a:b])
    assert s["esdf_z_m"] == pytest.approx(tr["esdf_z_m"][j])
    n = int(np.sum(tr["t_s"] <= t + 1e-9))
    assert len(s["path_p_m"]) == n and np.allclose(s["robot_m"], tr["p_m"][n - 1])
    assert set(s["predicted_cls"].tolist()) == {14}
    # before the first step: nothing driven, no plan, the robot at the start
    s0 = scene_at(tr, -1.0)
    assert len(s0["path_p_m"]) == 0 and len(s0["plan_p_m"]) == 0 and len(s0["observed_ijk"]) == 0
    with pytest.raises(BadArgumentError, match="t_s"):
        scene_at(tr, float("nan"))


def _pixels(png, rgb, tol=0.06) -> int:
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    return int(np.sum(np.all(np.abs(img - np.asarray(rgb) / 255.0) < tol, axis=-1)))


def test_the_picture_draws_the_flight_and_the_predicted_class(tmp_path, episode):
    world, r = episode
    tr = r.trace
    t_mid = float(tr["t_s"][len(tr["t_s"]) // 2])  # in the air: both modes driven so far
    p = plot_scene_3d(world, tr, tmp_path / "a" / "scene.png", t_s=t_mid)
    assert p.is_file() and p.stat().st_size > 20_000
    p0 = plot_scene_3d(world, tr, tmp_path / "scene0.png", t_s=-1.0)  # before the first plan: no map, no path
    # the legend shows the airborne colour in both pictures; the hop's path and plan add many pixels of it
    # (its driving is the vertical climb and descent alone, too short to count)
    assert _pixels(p, AIR_RGB) > _pixels(p0, AIR_RGB) + 200
    assert _pixels(p, class_rgb([14])[0]) > 200 and _pixels(p0, class_rgb([14])[0]) == 0
