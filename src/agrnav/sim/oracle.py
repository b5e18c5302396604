"""The ceilings of every prediction method: perception replaced by the ground truth.

A claim that prediction helps is read against what perfect prediction would give, on the same
worlds and seeds, paired (docs/decisions.md). Two oracles, both run with `agrnav`'s planner:

- `WindowOracle` (method `oracle_window`): at each perception call the robot-centred window is
  the world voxelised into that window (classes included, the floor layer too), written by the
  same query-based update and with the same timing as SCONet's output: a perfect network.
- `WorldOracle` (method `oracle_world`): the whole world voxelised at the map's resolution is
  known from the start (prediction layer = the world, ground classes = the floor patches); no
  perception call is made. The most any foresight can give this planner.

Both carry `needs_world`: the episode binds them to its world (`bind_world`) before its first step.

`TruthFiltered` (methods `agrnav_hits`, `oracle_phantoms`) is a diagnostic between the two ends: a
network's answer corrected by the truth of its window on one side only, so that what its misses cost
and what its false positives cost are measured apart, paired on the same worlds.
"""

from __future__ import annotations

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.mapping.prediction_update import NO_CLASS


class WindowOracle:
    """Predictor stand-in whose `predict_window(window, x)` returns the ground truth of `window`."""

    needs_world = True
    whole_world = False
    dtype_name = None

    def __init__(self) -> None:
        self.world = None

    def bind_world(self, world) -> None:
        self.world = world

    def _world(self):
        if self.world is None:
            raise BadArgumentError("WindowOracle: expected a world bound by bind_world(world) before predicting, "
                                   "found none")
        return self.world

    def predict_window(self, window, x=None) -> tuple[np.ndarray, np.ndarray]:
        """(occupied bool, classes uint8 with 0 where free) of the world in the window grid; `x`,
        the network's input, is ignored: the oracle sees through occlusions."""
        occ, cls = self._world().voxelize(window)
        return occ, np.where(occ, cls, 0).astype(np.uint8)

    def predict(self, occupancy):
        raise BadArgumentError("WindowOracle.predict: expected a call through predict_window(window, x) (the oracle "
                               "needs the window's pose), found a bare occupancy grid")


class WorldOracle(WindowOracle):
    """The whole world known from the start: `known_world(grid)` gives the layer's content."""

    whole_world = True

    def known_world(self, grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(occupied [X, Y, Z], classes [X, Y, Z], ground class [X, Y]) of the world on the map grid."""
        world = self._world()
        occ, cls = world.voxelize(grid)
        xs, ys = grid.axis_centers_m(0), grid.axis_centers_m(1)
        xy = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        ground = world.floor_class(xy).reshape(grid.shape[:2])
        ground = np.where(ground == 0, NO_CLASS, ground).astype(np.uint8)  # no floor patch: none known
        return occ, cls, ground


class TruthFiltered:
    """A network's answer with one kind of its errors removed by the ground truth of its window.

    mode "hits": only the voxels the network predicted that are truly occupied (its false positives
    removed, its misses kept): what its correct answers alone are worth. mode "phantoms": the perfect
    window plus the network's false positives (its misses filled): what its phantoms cost a perfect
    network. Classes: the network's on its own voxels, the truth's on the voxels only the truth adds.
    Everything else (input channels, probabilities, the confidence rule, a fine head) is the wrapped
    network's; `predict_window` (agrnav.sim.perception_step) calls `filter_window` on its answer.
    """

    needs_world = True
    whole_world = False
    MODES = ("hits", "phantoms")

    def __init__(self, network, mode: str) -> None:
        if mode not in self.MODES:
            raise BadArgumentError(f"TruthFiltered.mode: expected one of {self.MODES}, found {mode!r}")
        self.network, self.mode, self.truth = network, mode, WindowOracle()

    def __getattr__(self, name):  # the network's own interface (predict, predict_proba, in_channels, ...)
        if name in ("network", "mode", "truth", "predict_window"):
            raise AttributeError(name)
        return getattr(self.network, name)

    def bind_world(self, world) -> None:
        self.truth.bind_world(world)

    def filter_window(self, window, occupied, classes) -> tuple[np.ndarray, np.ndarray]:
        """(occupied, classes) on `window` (the grid the answer is on) after the correction of `mode`."""
        t_occ, t_cls = self.truth.predict_window(window)
        occupied = np.asarray(occupied, dtype=bool)
        classes = np.asarray(classes, dtype=np.uint8)
        if self.mode == "hits":
            keep = occupied & t_occ
            return keep, np.where(keep, classes, 0).astype(np.uint8)
        return occupied | t_occ, np.where(occupied, classes, t_cls).astype(np.uint8)
