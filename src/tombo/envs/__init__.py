"""Gymnasium environments of tombo's flight tasks (``pip install 'tombo[gym]'``).

    import gymnasium, tombo.envs
    env = gymnasium.make("tombo/Hover-v0", observations="velocity", turbulence="light")
    envs = gymnasium.make_vec("tombo/Hover-v0", num_envs=50)    # one mujoco.batch, N flights

``import tombo.envs`` registers one environment per task of ``ENVS`` (hover, station, path):
``tombo/Hover-v0`` (``HoverEnv``: its docstring documents the spaces, rewards, episode end and
arguments), ``tombo/Station-v0`` (``StationEnv``) and ``tombo/Path-v0`` (``PathEnv``: random
paths or a given one, the pilot preset's anax), each with the native vector environment
``FlightVectorEnv`` as its ``vector_entry_point``, so that ``gymnasium.make_vec`` steps every
flight in one batch rather than N copies of the single environment. All build on
``tombo.envs.flights``, which steps ``sim.Evaluator``'s batch.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as e:  # the optional extra
    raise ImportError("tombo.envs needs Gymnasium: pip install 'tombo[gym]'") from e

from tombo.envs.env import FlightEnv, HoverEnv, PathEnv, StationEnv
from tombo.envs.flights import FLYERS, Flights, Setup
from tombo.envs.vector import FlightVectorEnv

ENVS = {"hover": HoverEnv, "station": StationEnv, "path": PathEnv}  # the documented ones
# each one's registered arguments beyond its task (the path task's: the pilot preset's flyer)
DEFAULTS = {"path": {"preset": "pilot"}}


def env_id(task: str) -> str:
    """The Gymnasium id of a task: tombo/Hover-v0 for "hover"."""
    return f"tombo/{task.title()}-v0"


def register() -> list[str]:
    """Register the environments of ``ENVS`` (idempotent); returns their ids."""
    ids = []
    for name in ENVS:
        cls = ENVS[name]
        gid = env_id(name)
        if gid not in gymnasium.registry:
            gymnasium.register(id=gid, entry_point=f"{cls.__module__}:{cls.__name__}",
                               vector_entry_point="tombo.envs.vector:FlightVectorEnv",
                               kwargs={"task": name, **DEFAULTS.get(name, {})})
        ids.append(gid)
    return ids


IDS = register()

__all__ = ["ENVS", "FLYERS", "IDS", "FlightEnv", "FlightVectorEnv", "Flights", "HoverEnv",
           "PathEnv", "Setup", "StationEnv", "env_id", "register"]
