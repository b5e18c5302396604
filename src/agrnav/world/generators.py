"""Seeded world generators in a registry: the benchmark worlds of AGRNav's Table 1 and `street`.

The one place to import worlds from: importing it registers every built-in generator (they live in
`foresight_worlds`, `wall_worlds` and `street`, over the shared pieces of `layout`), and it exports what a
world of one's own needs: `register_world`, the checks `make_world` applies and the building blocks
(`Placer`, `mixed_floor`, `perimeter`, `square_pillar`, `heading`, `footprint_mask`); the layout dict a
generator returns is described in docs/CONTRACTS.md, "World layout contract".

AGRNav (Wang et al. 2024) section V benchmarks in a 20 x 20 x 5 m square room and a 3 x 30 x 5 m
corridor, which it describes as filled with random obstacles that leave many occluded, unknown regions.
The parent planners' simulation room is 20 x 20 m with 70-80 square pillars 0.8-1.2 m wide and
0.8-1.25 m tall (low enough to fly over or drive around) and a 1 m wall across the room that forces
one take-off; the start is (-8, 0, 0). Registered worlds:

* `square_room` (parameters: `RoomParams`, defaults `ROOM`): the 20 x 20 x 5 m room, start (-8, y)
  and goal (8, y) with y drawn in [-2, 2] m, floor tiles of road / sidewalk / terrain. No wall across
  the room: one low partition (0.2 m thick, 0.8-1.25 m tall, at x in [-2, 2] m) runs from side wall
  to side wall with 1-2 openings 1.6-2.4 m wide whose centres lie 1.5-4.5 m to either side of the
  start-goal line, so the way through is off the straight line and usually hidden behind pillars;
  2-4 occluder pairs (a pillar 2.5-7 m ahead of the start within 0.5 rad of the goal's bearing, and
  another 1.3-2.0 m right behind it on the same sight line, hidden); 2-4 low cars 1.4-2.2 x 0.8-1.1 m;
  then a field of the parent's pillars up to 70-80 in all (0.8-1.2 m wide, 0.8-1.25 m tall; 15 % are
  3-4 m tall and must be driven around), each either standing free or extending an earlier low wall
  of pillars at its end (50 %; turning by 90 degrees 30 % of the time), which grows walls, corners and
  pockets. How many fit depends on the draw (58-79 pillars, 5-19 of them 3-4 m tall, over seeds 0-99).
  Screened cups (`RoomParams.cups`: a U of low fence opening towards the start with a pillar in its
  mouth hiding the back wall, a dead end that looks like a way through) are implemented but off by
  default: measured with the simulator's planner, both the full-knowledge and the observed-map
  planner fly over a 4 m cup that stands on the route, which makes it a forced flight.
* `corridor` (`CorridorParams`, defaults `CORRIDOR`): 3 x 30 x 5 m along y, start (x, -13) and goal
  (x, 13) with x drawn in [-0.4, 0.4] m. 14-20 obstacles wanted against the side walls in
  y in [-11, 11] m (10-15 fit over seeds 0-99): square pillars 0.8-1.2 m (50 %), wall blocks reaching 0.8-1.3 m
  into the corridor and 0.3-1.0 m deep (30 %), low vehicles 0.8-1.1 x 1.4-2.2 m (20 %); pillars and
  blocks are 3-4 m tall 25 % of the time, else 0.8-1.25 m. 35 % of them stand right behind an
  earlier one on the same wall (touching it, or 1.3-2.0 m behind it), hidden behind it from the
  start. One corridor in ten draws a low full-width fence (the only forced flight), placed only where
  it keeps 1.3 m from every obstacle (1 of seeds 0-99 has one); otherwise a ground way always exists.
* `square_room_wall`, `corridor_wall`: the layouts these names had before (kept for comparison and
  reproduction, draw for draw): the room with a full-width 1 m wall, pillars, round pillars, cars
  and occluder pairs; the corridor with rows of obstacles that leave a passage or span the whole width.
* `overhang`, `indoor` (`agrnav.world.body_worlds`): worlds that test the body rather than the floor plan.
  `overhang`: the 20 x 20 x 5 m room with a low fence (0.8-1.1 m) across it at x in [-2.5, 2.5] m, 2-3
  trees next to it whose crowns (0.8-1.4 m radius, base 1.0-1.8 m, top 2.8-3.6 m) reach over it, 5-9 more
  such trees, 3-5 tables (top at 0.68-0.76 m on four legs), 2-3 gates (a beam at 1.1-1.6 m on two posts),
  low and tall pillars. `indoor`: 16 x 16 m under a ceiling drawn in [2.6, 3.0] m, the same fence, shelves
  up to the ceiling, cabinets 1.7-2.0 m (too tall to fly over under that ceiling), crates 0.8-1.2 m,
  tables, and 2-4 ducts hanging from the ceiling down to 1.7-2.1 m, two of them across the fence.
* `street`: a 40 x 40 x 10 m outdoor-like scene (buildings, trees, bushes, cars, poles, fences on
  road / sidewalk / terrain) for synthetic SCONet training data in SemanticKITTI's classes.

Rules of the two foresight worlds (`square_room`, `corridor`; `_Footprints`): two obstacles either
nearly touch (gap <= 0.3 m, nobody passes) or leave at least 1.3 m (drivable), never a gap in
between that one check would call open and another closed; a placement that would cut the ground
way between start and goal (passages at least 1.2 m, `GROUND_WAY_CLEARANCE_M`) is refused; nothing
stands within 1.2 m of start and goal. Obstacles meant to be driven around are at least 3 m tall
(`FORESIGHT_TALL_HEIGHT_M`), above the simulator's 3 m map. Whether the hidden obstacles matter to a
planner is measured by `benchmarks/bench_worlds.py`, not assumed here.

Every generator is deterministic for its seed. A layout that fails a check (start or goal without
clearance, start and goal disconnected for a robot that may fly over low obstacles but not over
tall ones, no obstacle hidden from the start in a benchmark world) is redrawn from the same
Generator, at most MAX_RESAMPLES times (an obstacle counts as a wall for the connectivity check when it
can be neither driven under, `passable_under`, nor flown over under the world's top, `flyable_over`);
the number of redraws is recorded on `World.resample_count`
(docs/bad_inputs.md row 25).
"""

from __future__ import annotations

from agrnav.world import body_worlds, foresight_worlds, street, wall_worlds  # noqa: F401 - importing them registers their worlds
from agrnav.world.body_worlds import _indoor, _overhang  # noqa: F401 - for tests
from agrnav.world.foresight_worlds import (  # noqa: F401 - the private ones for tests and digests
    CORRIDOR,
    ROOM,
    CorridorParams,
    RoomParams,
    _corridor,
    _square_room,
)
from agrnav.world.layout import (  # noqa: F401 - the private ones for tests
    _NEEDS_HIDDEN,
    _REGISTRY,
    BENCHMARK_SEED_LIMIT,
    DRIVE_UNDER_CLEARANCE_M,
    FLY_OVER_HEADROOM_M,
    GROUND_WAY_CLEARANCE_M,
    LAYOUT_OPTIONAL,
    LAYOUT_REQUIRED,
    MAX_RESAMPLES,
    PLANNER_MARGIN_M,
    ROBOT_RADIUS_M,
    START_CAMERA_HEIGHT_M,
    START_GOAL_CLEARANCE_M,
    TALL_OBSTACLE_M,
    TEST_SEED_BASE,
    TRAIN_SEED_BASE,
    VALID_SEED_BASE,
    Placer,
    connected_around_tall,
    connected_on_ground,
    feasible,
    flyable_over,
    footprint_mask,
    heading,
    hidden_from,
    make_world,
    mixed_floor,
    passable_under,
    perimeter,
    register_world,
    square_pillar,
    world_names,
)
from agrnav.world.street import _street  # noqa: F401 - for tests
from agrnav.world.wall_worlds import _corridor_wall, _square_room_wall  # noqa: F401 - for tests and digests

__all__ = ["BENCHMARK_SEED_LIMIT", "CORRIDOR", "DRIVE_UNDER_CLEARANCE_M", "FLY_OVER_HEADROOM_M",
           "GROUND_WAY_CLEARANCE_M", "LAYOUT_OPTIONAL", "LAYOUT_REQUIRED", "MAX_RESAMPLES", "PLANNER_MARGIN_M",
           "ROBOT_RADIUS_M", "ROOM", "START_CAMERA_HEIGHT_M", "START_GOAL_CLEARANCE_M",
           "TALL_OBSTACLE_M", "TEST_SEED_BASE", "TRAIN_SEED_BASE", "VALID_SEED_BASE", "CorridorParams", "Placer",
           "RoomParams", "connected_around_tall", "connected_on_ground", "feasible", "flyable_over",
           "footprint_mask", "heading", "hidden_from", "make_world", "mixed_floor", "passable_under", "perimeter",
           "register_world", "square_pillar", "world_names"]
