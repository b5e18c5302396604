"""Mapping: log-odds occupancy with ray casting, signed distance field, prediction update, snapshots.

No torch here. The submodules are imported lazily by attribute so that `import agrnav.mapping`
stays cheap (numba compiles on first use, from its on-disk cache afterwards).
"""

from __future__ import annotations

import importlib

#: Name -> module it lives in, relative to this package ("..traversal": the voxel walk that the map
#: shares with the synthetic data generator lives one level up, in agrnav.traversal).
_EXPORTS = {
    "OccupancyConfig": ".occupancy", "OccupancyMap": ".occupancy", "IntegrateReport": ".occupancy",
    "EsdfMap": ".esdf", "signed_distance": ".esdf",
    "traverse": "..traversal",
    "PredictionLayer": ".prediction_update", "PredictionUpdateConfig": ".prediction_update",
    "query_update": ".prediction_update", "merge_update": ".prediction_update",
    "combined_occupancy": ".prediction_update", "combined_ground_class": ".prediction_update",
    "ChangeLog": ".snapshots", "replay": ".snapshots",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module 'agrnav.mapping' has no attribute {name!r}")
