"""agrnav: autonomous navigation of air-ground robots in occlusion-prone places.

A Python reimplementation of AGRNav: SCONet semantic scene completion, a query-based update of
the occupancy map with the predictions, and an energy-saving hierarchical ground/air planner,
with the simulator and benchmark that reproduce the paper's comparison.
"""

__version__ = "0.1.0"
