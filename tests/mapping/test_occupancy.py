"""Log-odds occupancy: the parents' hit/miss counts, per-frame rules, bad point clouds, inflation."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from agrnav.config import from_dict
from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.grid import GridSpec
from agrnav.mapping.occupancy import OccupancyConfig, OccupancyMap
from agrnav.traversal import traverse

GRID = GridSpec((0.0, 0.0, 0.0), 0.1, (40, 30, 20))
EYE = np.array([0.05, 1.05, 1.05])


def frames_to_occupy(cfg: OccupancyConfig) -> int:
    """Count, from the config's probabilities alone, the hit frames a never-seen voxel needs."""
    p = cfg.p_min if cfg.p_prior is None else cfg.p_prior
    lo = math.log(p / (1 - p))
    n = 0
    while lo <= math.log(cfg.p_occupied / (1 - cfg.p_occupied)):
        lo = min(lo + math.log(cfg.p_hit / (1 - cfg.p_hit)), math.log(cfg.p_max / (1 - cfg.p_max)))
        n += 1
    return n


def frames_to_clear(cfg: OccupancyConfig) -> int:
    lo = math.log(cfg.p_max / (1 - cfg.p_max))
    n = 0
    while lo > math.log(cfg.p_occupied / (1 - cfg.p_occupied)):
        lo = max(lo + math.log(cfg.p_miss / (1 - cfg.p_miss)), math.log(cfg.p_min / (1 - cfg.p_min)))
        n += 1
    return n


def ijk(p):
    return tuple(GRID.world_to_index(np.asarray(p, float)))


def test_parents_hit_count_to_occupy():
    cfg = OccupancyConfig()
    n = frames_to_occupy(cfg)
    assert n == 6  # docs/facts.md, "Map": about 6 hit frames for a new voxel
    m = OccupancyMap(GRID, cfg)
    target = np.array([[1.05, 1.05, 1.05]])
    for frame in range(1, n + 1):
        m.integrate(target, EYE)
        assert m.occupied()[ijk(target[0])] == (frame == n)
    assert m.known()[ijk(target[0])]
    # The voxels in between were missed every frame: known and free.
    assert m.free_observed()[ijk([0.55, 1.05, 1.05])]
    assert m.occupied().sum() == 1


def test_parents_miss_count_to_clear():
    cfg = OccupancyConfig()
    n = frames_to_clear(cfg)
    assert n == 2  # docs/facts.md, "Map": 2 miss frames for a saturated one
    m = OccupancyMap(GRID, cfg)
    wall = np.array([[1.05, 1.05, 1.05]])
    for _ in range(20):
        m.integrate(wall, EYE)
    assert m.log_odds[ijk(wall[0])] == pytest.approx(cfg.l_max, rel=1e-6)
    beyond = np.array([[2.05, 1.05, 1.05]])
    for frame in range(1, n + 1):
        m.integrate(beyond, EYE)
        assert m.occupied()[ijk(wall[0])] == (frame < n)


def test_each_voxel_once_per_frame_and_hit_wins():
    cfg = OccupancyConfig()
    m = OccupancyMap(GRID, cfg)
    prior = cfg.l_prior
    a = [1.05, 1.05, 1.05]
    # 50 duplicates in A, 50 rays through A to points behind it (all in one frame).
    behind = np.array([[2.05 + 0.01 * i, 1.05, 1.05] for i in range(50)])
    pts = np.vstack([np.repeat([a], 50, axis=0), behind])
    rep = m.integrate(pts, EYE)
    assert m.log_odds[ijk(a)] == pytest.approx(prior + cfg.l_hit, abs=1e-6)
    mid = ijk([0.55, 1.05, 1.05])
    assert m.log_odds[mid] == pytest.approx(max(prior + cfg.l_miss, cfg.l_min), abs=1e-6)
    assert rep.n_points == 100 and rep.n_hit_voxels == len({ijk(p) for p in pts})
    # Voxel dedupe: one ray per end voxel.
    assert rep.n_rays_cast == len({ijk(p) for p in pts})


def test_matches_ray_oracle_on_random_cloud():
    rng = np.random.default_rng(1)
    cfg = OccupancyConfig()
    m = OccupancyMap(GRID, cfg)
    # One point per distinct voxel centre so that the ray-end cache changes nothing.
    cells = np.unique(rng.integers((0, 0, 2), GRID.shape, size=(400, 3)), axis=0)
    pts = GRID.index_to_world(cells)
    eye = np.array([2.02, 1.51, 1.03])
    near = np.linalg.norm(pts - eye, axis=1) >= cfg.min_range_m
    pts = pts[near]
    m.integrate(pts, eye)
    hit = GRID.points_to_occupancy(pts)
    flat, _ = traverse(GRID, eye, pts)
    miss = np.zeros(GRID.num_voxels, bool)
    miss[flat] = True
    miss = miss.reshape(GRID.shape) & ~hit
    expect = np.full(GRID.shape, cfg.l_prior, np.float32)
    expect[hit] = cfg.l_prior + cfg.l_hit
    expect[miss] = max(cfg.l_prior + cfg.l_miss, cfg.l_min)
    np.testing.assert_allclose(m.log_odds, expect, atol=1e-6)
    np.testing.assert_array_equal(m.known(), hit | miss)
    np.testing.assert_array_equal(m.free_observed_last_frame(), miss)


def test_floor_never_becomes_obstacle_and_records_ground_class():
    m = OccupancyMap(GRID, OccupancyConfig())
    xs, ys = np.meshgrid(np.linspace(0.3, 3.5, 60), np.linspace(0.2, 2.8, 50), indexing="ij")
    floor = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    floor[::7, 2] = 0.1  # still ground: z <= ground_max_z_m
    cls = np.full(len(floor), 9, np.int64)  # road
    for _ in range(10):
        rep = m.integrate(floor, EYE, classes=cls)
    assert not m.occupied().any() and not m.known().any()
    assert rep.n_ground == len(floor)
    cols = {tuple(v) for v in GRID.world_to_index(floor)[:, :2]}
    gc = m.ground_class
    assert all(gc[c] == 9 for c in cols)
    assert (gc == 255).sum() == GRID.shape[0] * GRID.shape[1] - len(cols)


def test_empty_cloud_changes_nothing():
    m = OccupancyMap(GRID, OccupancyConfig())
    m.integrate(np.array([[1.05, 1.05, 1.05]]), EYE)
    before = m.log_odds.copy()
    rep = m.integrate(np.zeros((0, 3)), EYE)
    assert rep.n_points == 0 and rep.box_empty and rep.n_rays_cast == 0
    np.testing.assert_array_equal(m.log_odds, before)
    assert m.frame_count == 1


@pytest.mark.parametrize("shape", [(5,), (5, 2), (3, 7), (7, 5), (2, 3, 3)])
def test_wrong_cloud_shapes_raise(shape):
    m = OccupancyMap(GRID)
    with pytest.raises(BadArgumentError, match="points_m"):
        m.integrate(np.ones(shape), EYE)


def test_xyzi_and_dtypes_and_no_mutation():
    rng = np.random.default_rng(2)
    # Values every dtype below holds exactly, so all variants must give the very same map.
    pts = rng.uniform((0.5, 0.2, 0.3), (3.5, 2.8, 1.8), (300, 3)).astype(np.float16).astype(np.float64)
    ref = OccupancyMap(GRID)
    ref.integrate(pts, EYE)
    xyzi = np.hstack([pts, rng.random((300, 1))])
    wide = np.hstack([pts, pts])
    variants = [xyzi, pts.astype(np.float32), pts.astype(np.float16), np.asfortranarray(pts), wide[:, :3]]
    assert not variants[-1].flags.c_contiguous
    for v in variants:
        keep = v.copy()
        v = v.view()
        v.flags.writeable = False
        m = OccupancyMap(GRID)
        m.integrate(v, EYE)
        np.testing.assert_array_equal(m.log_odds, ref.log_odds)
        np.testing.assert_array_equal(v, keep)
    ints = np.array([[3, 2, 1]], dtype=np.int32)
    m = OccupancyMap(GRID)
    m.integrate(ints, np.array([0, 2, 1], dtype=np.int64))
    assert m.log_odds[ijk([3, 2, 1])] > m.cfg.l_prior


def test_nan_points_filtered_counted_warned_once():
    m = OccupancyMap(GRID)
    pts = np.array([[1.05, 1.05, 1.05], [np.nan, 1, 1], [1, np.inf, 1], [1, 1, -np.inf]])
    with pytest.warns(RuntimeWarning, match="NaN or Inf"):
        rep = m.integrate(pts, EYE)
    assert rep.n_nan_dropped == 3 and rep.n_hit_voxels == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rep = m.integrate(pts, EYE)
    assert rep.n_nan_dropped == 3


@pytest.mark.parametrize("origin", [[np.nan, 1, 1], [1, 1], [0, 0, 0, 0], ["a", "b", "c"]])
def test_bad_origin_raises(origin):
    with pytest.raises(BadArgumentError, match="origin_m"):
        OccupancyMap(GRID).integrate(np.array([[1.0, 1.0, 1.0]]), np.array(origin, dtype=object)
                                     if isinstance(origin[0], str) else origin)


def test_out_of_bounds_points_never_wrap():
    m = OccupancyMap(GRID)
    top = GRID.max_m
    pts = np.array([[-0.05, 1.05, 1.05],          # would wrap to x index -1
                    [top[0], 1.05, 1.05],         # exactly on the upper bound: index == size
                    [1.05, -0.35, 1.05], [1.05, 1.05, top[2] + 0.01]])
    eye = np.array([1.05, 1.05, 1.05])
    for _ in range(10):
        rep = m.integrate(pts, eye)
    assert rep.n_out_of_bounds == 4 and rep.n_hit_voxels == 0
    assert not m.occupied().any()
    assert not m.occupied()[-1].any() and not m.occupied()[:, -1].any()
    # The part of each ray inside the map is free.
    assert m.free_observed()[0, 10, 10] and m.free_observed()[-1, 10, 10]


def test_far_points_give_misses_to_max_range_only():
    cfg = OccupancyConfig(max_range_m=2.0)
    big = GridSpec((0.0, 0.0, 0.0), 0.1, (60, 10, 10))
    m = OccupancyMap(big, cfg)
    eye = np.array([0.05, 0.55, 0.55])
    rep = m.integrate(np.array([[5.55, 0.55, 0.55], [1e6, 0.55, 0.55]]), eye)
    assert rep.n_clipped_range == 2 and rep.n_hit_voxels == 0
    known_x = np.flatnonzero(m.known()[:, 5, 5])
    assert known_x.min() == 0 and known_x.max() == 19  # cut at 2.0 m = x 2.05: voxel 20 holds the cut point
    assert not m.known()[21:].any()


def test_near_points_dropped_and_local_box_cuts():
    m = OccupancyMap(GRID, OccupancyConfig(local_update_half_m=(1.0, 5.0, 5.0)))
    rep = m.integrate(np.array([[0.1, 1.1, 1.1], [3.05, 1.05, 1.05]]), EYE)
    assert rep.n_too_near == 1 and rep.n_clipped_range == 1 and rep.n_hit_voxels == 0
    assert np.flatnonzero(m.known()[:, 10, 10]).max() == 9


def test_origin_outside_map_is_clipped_and_report_box_bounds_changes():
    m = OccupancyMap(GRID)
    before = m.log_odds.copy()
    rep = m.integrate(np.array([[1.05, 1.05, 1.05], [2.05, 2.05, 0.55]]), np.array([-1.0, 1.05, 1.05]))
    assert m.occupied().sum() == 0 and m.known()[0, 10, 10]
    changed = np.argwhere(m.log_odds != before)
    assert len(changed) and np.all(changed >= rep.box_lo) and np.all(changed < rep.box_hi)


def test_inflated_uses_policy_and_default_radius():
    g = GridSpec((0.0, 0.0, 0.0), 0.1, (8, 8, 8))
    m = OccupancyMap(g)
    for _ in range(6):
        m.integrate(np.array([[0.45, 0.45, 0.45]]), np.array([0.05, 0.45, 0.45]))
    inf = m.inflated()
    assert inf.sum() == 7 and inf[4, 4, 4] and inf[3, 4, 4] and inf[4, 4, 5] and not inf[3, 3, 4]
    assert m.inflated(0.0).sum() == 1
    strict = OccupancyMap(g, OccupancyConfig(unknown_is_free=False))
    assert strict.blocked().all()  # docs/bad_inputs.md row 16: an unknown map is all blocked under that policy
    assert not OccupancyMap(g).blocked().any()
    with pytest.raises(BadArgumentError, match="radius_m"):
        m.inflated(-1.0)


def test_views_are_read_only():
    m = OccupancyMap(GRID)
    with pytest.raises(ValueError):
        m.log_odds[0, 0, 0] = 5
    with pytest.raises(ValueError):
        m.ground_class[0, 0] = 1


def test_classes_checked():
    m = OccupancyMap(GRID)
    pts = np.array([[1.0, 1.0, 0.0]])
    with pytest.raises(BadArgumentError, match="classes"):
        m.integrate(pts, EYE, classes=np.array([1, 2]))
    with pytest.raises(BadArgumentError, match="classes"):
        m.integrate(pts, EYE, classes=np.array([300]))


@pytest.mark.parametrize("bad", [{"p_hit": 0.4}, {"p_miss": 0.6}, {"p_occupied": 0.95}, {"p_min": 0.0},
                                 {"p_prior": 0.85}, {"min_range_m": 6.0}, {"local_update_half_m": [1.0, 0.0, 1.0]},
                                 {"inflation_m": -0.1}, {"unknown_is_free": 1}, {"bogus": 1}])
def test_config_validation(bad):
    with pytest.raises(BadConfigError):
        from_dict(OccupancyConfig, bad)


def test_config_yaml_round_trip(tmp_path):
    from agrnav.config import load_yaml, save_yaml
    cfg = OccupancyConfig(inflation_m=0.3, unknown_is_free=False)
    assert load_yaml(OccupancyConfig, save_yaml(cfg, tmp_path / "occ.yaml")) == cfg


def test_chunked_cloud_equals_one_pass(monkeypatch):
    import agrnav.mapping.occupancy as occ_mod
    rng = np.random.default_rng(9)
    pts = rng.uniform((-0.5, -0.5, -0.2), (4.5, 3.5, 2.5), (5000, 3))
    pts[::50] = np.nan
    cls = rng.integers(0, 20, len(pts))
    ref = OccupancyMap(GRID)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r1 = ref.integrate(pts, EYE, cls)
        monkeypatch.setattr(occ_mod, "CHUNK_POINTS", 333)
        m = OccupancyMap(GRID)
        r2 = m.integrate(pts, EYE, cls)
    assert r1 == r2
    np.testing.assert_array_equal(m.log_odds, ref.log_odds)
    np.testing.assert_array_equal(m.ground_class, ref.ground_class)


def test_many_duplicate_and_far_points_bounded():
    # docs/bad_inputs.md row 7 in small: duplicates collapse to one ray per end voxel; far points are cut.
    pts = np.repeat([[1.05, 1.05, 1.05], [1e6, 2e5, 3e5]], 200_000, axis=0)
    rep = OccupancyMap(GRID).integrate(pts, EYE)
    assert rep.n_rays_cast == 2 and rep.n_clipped_range == 200_000 and rep.n_hit_voxels == 1
