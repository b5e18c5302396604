"""One depth frame into the occupancy map: the simulator's sensing rule, shared with `agrnav replay`.

AGRNav paper, section III and Fig. 2 (depth frames are fused into the occupancy map), with the parent
planners' treatment of rays (docs/facts.md section 4). A frame is a set of rays from one origin
(`agrnav.world.camera.Rays`: unit directions, the range of each return, the range at which the
camera's depth gate ends, and which rays saw something nearer than the gate). The map is given:
- the rays with a return, as points pushed `INTO_SURFACE_M` (0.1 mm) along the ray into the surface
  they hit: a hit on a face that lies on the map's lattice would otherwise round into the free voxel in
  front of it about half the time, and the map would hold obstacles one voxel fatter than they are;
- the rays with no return within the depth gate, as points `FAR_RAY_FACTOR` times the gate's range along
  the ray: beyond the map's range, so they carve free space up to it and hit nothing, as a depth
  sensor's "no return" does in the parents' mapping;
- nothing for rays that saw something nearer than the gate (they tell nothing about the space ahead).

The simulator's camera (agrnav.sim.episode, step 1) and a recorded depth image (agrnav.replay, which
builds the same `Rays` from the image; docs/CONTRACTS.md, "Replay") both go through `frame_points`.
"""

from __future__ import annotations

import numpy as np

from agrnav.world.camera import INTO_SURFACE_M, Rays

#: A ray without a return ends this many times the depth gate's range along it: past the map's range
#: (`OccupancyConfig.max_range_m`, the same 5 m as the camera's gate), so it gives misses only.
FAR_RAY_FACTOR = 1.05


def frame_points(rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points [N, 3], classes uint8 [N], surface points [H, 3]) of one frame: `points` and `classes`
    are what `OccupancyMap.integrate(points, rays.origin_m, classes)` fuses (the pushed hits, then the
    far ends of the rays without a return, class 0); `surface` the pushed hits alone (the last frame's
    points, EpisodeConfig.perception_input "last_frame")."""
    hit = np.isfinite(rays.t_m)
    far = ~hit & ~rays.too_near
    surface = rays.origin_m + rays.dirs[hit] * (rays.t_m[hit, None] + INTO_SURFACE_M)
    pts = np.concatenate([surface, rays.origin_m + rays.dirs[far] * (rays.max_t_m[far, None] * FAR_RAY_FACTOR)])
    cls = np.concatenate([rays.classes[hit], np.zeros(int(far.sum()), dtype=np.uint8)])
    return pts, cls, surface


__all__ = ["FAR_RAY_FACTOR", "frame_points"]
