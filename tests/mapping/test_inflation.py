"""The one inflation rule: brute-force ball oracle, and the map, the planner's view and the
simulator's planning maps agree voxel for voxel on the inflated set."""

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.mapping.inflation import ball_offsets, inflate


def brute_inflate(mask, r_vox):
    out = np.zeros_like(mask)
    occ = np.argwhere(mask)
    for idx in np.argwhere(np.ones_like(mask)):
        if len(occ) and (((occ - idx) ** 2).sum(1) <= r_vox * r_vox + 1e-9).any():
            out[tuple(idx)] = True
    return out


def brute_body(mask, r_vox, rise_vox, walls):
    """The capsule rule by brute force: voxel q is blocked when some occupied voxel (or, with walls,
    a voxel of the layer just outside the sides and the top) lies within r_vox of q + t z for an
    integer t in 0..rise_vox."""
    nx, ny, nz = mask.shape
    occ = [tuple(v) for v in np.argwhere(mask)]
    if walls:
        for i in range(-1, nx + 1):
            for j in range(-1, ny + 1):
                for k in range(0, nz + 1):
                    if i in (-1, nx) or j in (-1, ny) or k == nz:
                        occ.append((i, j, k))
    occ = np.array(occ, dtype=float).reshape(-1, 3)
    out = np.zeros_like(mask)
    for idx in np.argwhere(np.ones_like(mask)):
        for t in range(rise_vox + 1):
            q = idx + np.array([0, 0, t])
            if len(occ) and (((occ - q) ** 2).sum(1) <= r_vox * r_vox + 1e-9).any():
                out[tuple(idx)] = True
                break
    return out


@pytest.mark.parametrize("r_vox", [0.0, 0.5, 1.0, 1.5, 2.0, 3.5, 4.0])
def test_inflate_matches_ball_brute_force(r_vox):
    rng = np.random.default_rng(int(r_vox * 10))
    mask = rng.random((9, 8, 7)) < 0.03
    np.testing.assert_array_equal(inflate(mask, 0.1, r_vox * 0.1), brute_inflate(mask, r_vox))


def test_ball_sizes_at_the_radii_in_use():
    # 0.35 m at 0.1 m: centres within 3.5 voxels (the rounded-up 4-voxel ball would hold 257)
    assert len(ball_offsets(0.35, 0.1)) == 179
    assert len(ball_offsets(0.4, 0.1)) == 257
    assert len(ball_offsets(0.0, 0.1)) == 1
    with pytest.raises(BadArgumentError, match="radius_m"):
        ball_offsets(-0.1, 0.1)
    with pytest.raises(BadArgumentError, match="voxel_m"):
        inflate(np.zeros((2, 2, 2), bool), 0.0, 0.3)


@pytest.mark.parametrize("clearance", ["capsule", "ball"])
@pytest.mark.parametrize("radius_m", [0.3, 0.35, 0.4])
def test_map_planner_and_episode_agree_on_the_inflated_set(radius_m, clearance):
    from agrnav.mapping.occupancy import OccupancyConfig, OccupancyMap
    from agrnav.planning.map_view import PlanningMap
    from agrnav.sim.episode_config import EpisodeConfig
    from agrnav.sim.planning_maps import PlanningMaps

    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (30, 28, 14))
    omap = OccupancyMap(grid, OccupancyConfig(inflation_m=radius_m))
    rng = np.random.default_rng(7)
    for _ in range(8):  # a few hits, each seen often enough to be occupied
        p = rng.uniform([0.5, 0.5, 0.3], [2.5, 2.3, 1.1])
        for _ in range(8):
            omap.integrate(p[None], np.array([p[0], 0.05, p[2]]))
    occ = omap.blocked()
    assert occ.any()
    cfg = EpisodeConfig(inflation_m=radius_m, body_clearance=clearance)
    rise, walls = cfg.body_rise_m, cfg.map_walls
    assert (rise, walls) == ((0.3, True) if clearance == "capsule" else (0.0, False))
    from_map = omap.inflated(rise_m=rise, walls=walls)
    from_planner = PlanningMap.from_occupancy(grid, occ, radius_m, rise_m=rise, walls=walls).occupied_inflated
    sim = PlanningMaps(grid, cfg)
    sim.refresh(occ)
    np.testing.assert_array_equal(from_map, from_planner)
    np.testing.assert_array_equal(from_map, sim.inflated)
    np.testing.assert_array_equal(from_map, brute_body(occ, radius_m / 0.1, round(rise / 0.1), walls))
    # the simulator's point check (ball of offsets around each point) says the same
    pts = grid.index_to_world(np.argwhere(np.ones(grid.shape, bool))[::37])
    for p in pts:
        ijk = tuple(grid.world_to_index(p[None])[0])
        assert sim.blocked(p[None], occ) == bool(from_map[ijk])


# ----- the body's capsule and the map's walls -------------------------------------------------
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from agrnav.mapping.inflation import body_offsets, rise_voxels, wall_band  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.3, 0.35, 0.4]), st.integers(1, 4))
def test_capsule_equals_ball_for_obstacles_standing_on_the_floor(seed, radius_m, rise_vox):
    # Columns from the floor layer up to a random height: the capsule adds nothing to the ball.
    rng = np.random.default_rng(seed)
    tops = np.where(rng.random((10, 9)) < 0.12, rng.integers(1, 8, (10, 9)), 0)
    occ = np.arange(8)[None, None, :] < tops[:, :, None]
    np.testing.assert_array_equal(inflate(occ, 0.1, radius_m, rise_vox * 0.1), inflate(occ, 0.1, radius_m))


def _voxel_cube_distance(center, voxels_ijk, voxel_m):
    lo = voxels_ijk * voxel_m
    d = np.maximum(np.maximum(lo - center, center - (lo + voxel_m)), 0.0)
    return np.sqrt((d ** 2).sum(1))


@pytest.mark.parametrize("seed", range(4))
def test_a_voxel_the_capsule_leaves_free_holds_the_whole_body(seed):
    # Random floating voxels (crowns, table tops, ducts): with the capsule and walls, the body sphere
    # (radius r, its lowest point at a free voxel's centre) keeps clear of every occupied voxel cube and
    # stays inside the grid's sides and below its top. With the plain ball it does not (the reason for
    # the capsule).
    r, vox = 0.3, 0.1
    rng = np.random.default_rng(seed)
    occ = rng.random((14, 13, 16)) < 0.01
    occ[:, :, 0] = False
    free_capsule = ~inflate(occ, vox, r + vox, r, walls=True)
    free_ball = ~inflate(occ, vox, r + vox)
    cells = np.argwhere(occ)
    top = occ.shape[2] * vox
    ball_ok = True
    for q in np.argwhere(free_capsule | free_ball):
        c = (q + 0.5) * vox + np.array([0.0, 0.0, r])  # the sphere's centre, r above the lowest point
        clear = _voxel_cube_distance(c, cells, vox).min() > r
        inside = np.all(c[:2] - r > 0) and np.all(c[:2] + r < np.array(occ.shape[:2]) * vox) and c[2] + r < top
        if free_capsule[tuple(q)]:
            assert clear and inside, q
        elif not clear:
            ball_ok = False
    assert not ball_ok, "the ball should let the body touch a floating voxel somewhere"


def test_body_offsets_and_the_wall_band_by_hand():
    # The capsule's offsets: the ball lifted by 0..k voxels, unique.
    off = body_offsets(0.2, 0.1, 0.2)
    want = {tuple(o + np.array([0, 0, dz])) for o in ball_offsets(0.2, 0.1) for dz in range(3)}
    assert {tuple(o) for o in off} == want and len(off) == len(want)
    np.testing.assert_array_equal(body_offsets(0.3, 0.1, 0.0), ball_offsets(0.3, 0.1))
    assert rise_voxels(0.3, 0.1) == 3 and rise_voxels(0.0, 0.1) == 0
    with pytest.raises(BadArgumentError, match="rise_m"):
        rise_voxels(-0.1, 0.1)
    with pytest.raises(BadArgumentError, match="rise_m"):
        inflate(np.zeros((3, 3, 3), bool), 0.1, 0.3, float("nan"))
    # 0.4 m at 0.1 m: four voxels at each side, 4 + 3 under the top with a 0.3 m rise, none at the floor.
    band = wall_band((12, 11, 10), 0.1, 0.4, 0.3)
    assert band[:4].all() and band[-4:].all() and band[:, :4].all() and band[:, -4:].all()
    assert band[:, :, 3:].all() and not band[4:-4, 4:-4, :3].any()
    assert not wall_band((12, 11, 10), 0.1, 0.0).any()  # no margin and no rise: the walls block nothing
