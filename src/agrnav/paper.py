"""The AGRNav paper's numbers that several layers use, in one home (docs/facts.md section 1).

Table 2 (powers measured on the real robot) and the parent planners' mode rule: on the ground when
z < 0.1 m, airborne otherwise, hovering when airborne and slower than a small horizontal speed.
Configs take their defaults from here (sim.energy.EnergyConfig, planning's search / planner / Fan
configs), so a change of a number is one edit.
"""

from __future__ import annotations

#: Table 2: power while flying (W).
FLY_POWER_W = 987.61
#: Table 2: power while hovering (W).
HOVER_POWER_W = 532.07
#: Table 2: power while driving on the ground (W).
GROUND_POWER_W = 197.52
#: Mode rule of the parent planners: on the ground when z is below this height (m).
GROUND_Z_M = 0.1
#: Airborne and slower than this horizontally counts as hovering (m/s); the paper gives no number.
HOVER_SPEED_MPS = 0.2
#: Section V: the vehicle's speed limit (m/s): the simulated robot's, every planner's velocity limit per axis and the
#: nominal ground speed of speed compensation.
MAX_SPEED_MPS = 2.5
#: The parent planners' acceleration limit per axis (m/s^2, docs/facts.md section 4): the planners' default and
#: the vehicle limit of the simulator's landing metric.
MAX_ACC_MPS2 = 2.0
#: The parent planners' receding horizon (m, docs/facts.md section 4): the search stops at the first node this far
#: from the start. TABV as published (`zhang`) and the Fan baseline keep it; our planner's default is longer
#: (planning.kinodynamic.SearchConfig.horizon_m, docs/decisions.md "Receding horizon of 10 m").
PARENT_HORIZON_M = 5.0
#: The parent planners' node pool of the kinodynamic search (Fast-Planner's `search/allocate_num`, docs/facts.md
#: section 4): the search gives up when it has stored this many nodes. Every kinodynamic planner here
#: (planning.kinodynamic.SearchConfig.max_nodes) uses it; docs/decisions.md "Node budget of the parents".
PARENT_NODE_BUDGET = 100_000
