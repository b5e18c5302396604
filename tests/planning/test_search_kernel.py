"""The contract between the kinodynamic front end and its numba kernel: every setting lands in the slot the
kernel reads, the slot and counter names do not collide, and the kernel gives the same search as plain
Python (what benchmarks/bench_planning.py relies on to time numba against Python)."""

import dataclasses

import numpy as np
from crafted_maps import ROOM, wall_room

from agrnav.planning import kinodynamic, search_kernel
from agrnav.planning.kinodynamic import SearchConfig, SearchStatus, search


def _slots(prefix):
    return {name: getattr(search_kernel, name) for name in dir(search_kernel)
            if name.startswith(prefix) and name[len(prefix):].isupper()}


def test_slot_names_cover_each_array_once():
    for prefix, size in (("P_", search_kernel.N_PARAMS), ("IP_", search_kernel.N_IPARAMS),
                         ("C_", search_kernel.N_COUNTERS)):
        slots = _slots(prefix)
        assert sorted(slots.values()) == list(range(size)), (prefix, slots)


def test_every_setting_lands_in_its_slot():
    # Distinct values everywhere, so a setting written to a wrong slot (or a slot left unset) shows up.
    cfg = SearchConfig(max_vel_mps=2.1, max_acc_mps2=1.7, tau_s=0.55, rho=9.5, goal_tolerance_m=0.21,
                       shot_radius_m=2.9, heuristic_weight=1.9, pos_bin_m=0.19, vel_bin_mps=1.3, check_step_m=0.045,
                       ground_z_m=0.11, air_power_ratio=4.7, max_curvature_1pm=0.45,
                       curvature_min_speed_mps=0.33, shot_patience=140, air_heuristic="crossing",
                       parent_frontier_penalty=True, allow_flight=False, max_nodes=1234)
    params, iparams = kinodynamic._kernel_params(cfg, 7.25, 13)
    k = search_kernel
    expected = {k.P_VMAX: 2.1, k.P_AMAX: 1.7, k.P_TAU: 0.55, k.P_RHO: 9.5, k.P_HORIZON: 7.25, k.P_GOAL_TOL: 0.21,
                k.P_SHOT_RADIUS: 2.9, k.P_W_HEUR: 1.9, k.P_POS_BIN: 0.19, k.P_VEL_BIN: 1.3, k.P_GROUND_Z: 0.11,
                k.P_AIR_RATIO: 4.7, k.P_KMAX: 0.45, k.P_VMIN_CURV: 0.33, k.P_CHECK_STEP: 0.045, k.P_PATIENCE: 140,
                k.P_AIR_TERM: k.AIR_CROSSING}
    assert params.shape == (k.N_PARAMS,) and len(expected) == k.N_PARAMS
    assert {i: params[i] for i in range(k.N_PARAMS)} == expected
    assert iparams.dtype == np.int64
    assert {k.IP_FRONTIER: 1, k.IP_ALLOW_FLIGHT: 0, k.IP_N_CHECK: 13, k.IP_MAX_NODES: 1234} == \
        {i: iparams[i] for i in range(k.N_IPARAMS)}
    none = kinodynamic._kernel_params(dataclasses.replace(cfg, air_heuristic="none"), 7.25, 13)[0]
    assert none[k.P_AIR_TERM] == k.AIR_NONE != k.AIR_CROSSING


def test_a_fresh_search_starts_running_with_only_the_start_node():
    c = kinodynamic._new_counters()
    assert c[search_kernel.C_STATUS] == SearchStatus.RUNNING
    assert c[search_kernel.C_HEAP_SIZE] == 1 and c[search_kernel.C_NODES] == 1 and c[search_kernel.C_EXPANDED] == 0
    assert c[search_kernel.C_RESULT] == c[search_kernel.C_SHOT_NODE] == c[search_kernel.C_FIRST_SHOT_AT] == -1


def test_the_kernel_as_plain_python_gives_the_same_search(monkeypatch):
    occ = wall_room()
    # Small budgets (pure Python is slow): one search runs out of nodes, one flies over the wall and ends
    # with a shot to the goal (landings are tried, and some stored, from every airborne node on the way).
    statuses = []
    for cfg, start, goal in ((SearchConfig(max_nodes=150, time_budget_s=600.0), (-8, 0, 0), (-2, 0, 0)),
                             (SearchConfig(max_nodes=1500, time_budget_s=600.0), (-5.0, 0, 0), (-3.0, 0.5, 0))):
        args = (start, np.zeros(3), goal, occ, ROOM.origin, ROOM.voxel_m, cfg)
        compiled = search(*args)
        with monkeypatch.context() as m:
            m.setattr(kinodynamic, "_search_chunk", search_kernel._search_chunk.py_func)
            python = search(*args)
        assert python.status == compiled.status
        assert (python.nodes_expanded, python.nodes_stored) == (compiled.nodes_expanded, compiled.nodes_stored)
        assert python.cost == compiled.cost or (np.isinf(python.cost) and np.isinf(compiled.cost))
        assert len(python.edges) == len(compiled.edges)
        for a, b in zip(python.edges, compiled.edges):
            assert a.kind == b.kind and a.duration_s == b.duration_s
            assert np.array_equal(a.p0, b.p0) and np.array_equal(a.v0, b.v0) and np.array_equal(a.u, b.u)
        statuses.append(compiled.status)
    assert statuses == [SearchStatus.BUDGET, SearchStatus.REACHED_GOAL]
