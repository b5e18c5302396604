"""Closed-loop simulator: robot, energy meter, episode loop and the registry of navigation methods.

Lazy on purpose: `from agrnav.sim import run_episode` works without importing torch until a
method that needs a network is built.
"""

from agrnav.sim.energy import EnergyConfig, EnergyModel, Mode
from agrnav.sim.robot import RobotConfig, RobotState

__all__ = ["EnergyConfig", "EnergyModel", "Mode", "RobotConfig", "RobotState", "EpisodeConfig", "EpisodeResult",
           "run_episode", "make_method", "method_names", "register_method"]


def __getattr__(name):
    if name in ("EpisodeConfig", "EpisodeResult", "run_episode"):
        from agrnav.sim import episode

        return getattr(episode, name)
    if name in ("make_method", "method_names", "register_method"):
        from agrnav.sim import methods

        return getattr(methods, name)
    raise AttributeError(name)
