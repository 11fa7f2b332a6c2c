"""Tasks: what a flight is rewarded for, as named terms over a :class:`tombo.sim.Result`.

A task is a :class:`tombo.tasks.base.Task`: a frozen dataclass with ``name``, ``target`` and
``terms(result) -> {name: (P,) array}``; the base gives ``fitness(result) -> (P,)`` (the sum of
the terms; failed individuals get ``-inf``, the worst), ``metrics`` and the field checks.
New tasks are new modules registered in ``TASKS``, not edits of old ones.
"""

import dataclasses
from typing import ClassVar

from tombo.tables import to_dataclass
from tombo.tasks.base import Task
from tombo.tasks.hover import AltitudeTask, HoverTask
from tombo.tasks.path import ForwardTask, PathTask
from tombo.tasks.station import StationTask

TASKS: dict[str, type[Task]] = {HoverTask.name: HoverTask, StationTask.name: StationTask,
                                PathTask.name: PathTask, ForwardTask.name: ForwardTask}


@dataclasses.dataclass(frozen=True)
class TaskName:
    """A config's ``[task]`` section: ``name``, and the fields of every task in ``TASKS`` (the
    task named takes its own; a field that several tasks have is one key)."""

    name: str = "hover"
    """The fitness (tombo.tasks): hover (seed Eq. 2), or beyond the seed station (hold a point),
    path (follow a path: random waypoint sequences in training, ``tombo fly``) or forward
    (straight flight at a speed and heading)."""

    CHOICES: ClassVar[dict[str, tuple]] = {"name": tuple(TASKS)}


def make(name: str, **params):
    """The task registered as ``name`` with its parameters."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; allowed: {', '.join(sorted(TASKS))}")
    return TASKS[name](**params)


def from_section(section: dict):
    """The task of a config's ``[task]`` section: ``section["name"]``'s, built from the keys
    that are its fields (``tombo.tables.to_dataclass``)."""
    return to_dataclass(TASKS[section["name"]], section)


__all__ = ["TASKS", "AltitudeTask", "ForwardTask", "HoverTask", "PathTask", "StationTask", "Task",
           "TaskName", "from_section", "make"]
