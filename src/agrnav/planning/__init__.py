"""Energy-saving hierarchical air-ground planning (AGRNav section IV-C) and the Fan et al. baseline.

Front end: kinodynamic hybrid A* (kinodynamic.py); back end: uniform cubic B-spline (bspline.py)
optimised against the ESDF (optimizer.py); facade: planner.py; semantic ground speed:
speed_compensation.py; baseline: fan.py; a runnable look at it: demo.py.
"""

from agrnav.planning.map_view import PlanningMap
from agrnav.planning.planner import Planner, PlannerConfig, PlanResult, PlanStatus, Trajectory
from agrnav.planning.state import State

__all__ = ["PlanningMap", "Planner", "PlannerConfig", "PlanResult", "PlanStatus", "State", "Trajectory"]
