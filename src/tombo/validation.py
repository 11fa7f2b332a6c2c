"""Picking the kept controller by validation flights (``episode.keep = "validated"``; beyond the
seed).

    validator = Validator(config, model)
    if validator.due(generation):
        row = validator.score(genome)        # ValidationRow: generation's score and airtimes

Under variation every generation flies other conditions, so neither a generation's best nor
CMA-ES's latest mean is a fair pick: the mean drifts from generation to generation (what was
measured: docs/beyond.md, "Why the presets' values").
A validator flies the candidate on fixed flights that training never flies: the same
``validation_flights`` random starts (the config's ``[start]``) once in still air and once in
the config's full wind (its draws, turbulence and gusts, after the curriculum), each
``validation_seconds`` long, in the training's drag. With ``episode.validation_wind = "top"``
the wind flights keep those draws (directions, gusts, turbulence seeds) but every steady wind
blows at the top of ``wind.random_speed``: the strongest wind training meets, where the draws
give most flights a light one. Its score is the mean of the two
conditions' aggregate fitness (``episode.aggregate``); every candidate meets the same flights,
so scores of different generations compare. Validation runs from the curriculum's end (before
it, the means have not met the wind) every ``validate_every`` generations, and at the last one.
The flights' seeds come from the training seed through their own stream, apart from every
generation's and from the test seeds of ``tombo eval``.
"""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np

from tombo import config as cfg
from tombo import runs, variation, wings
from tombo.controllers.ann import MLP
from tombo.episodes import episode, make_evaluator

_STREAM = 0x56414C49  # "VALI": spawn key of the validation flights' seeds
COLUMNS = runs.VALIDATION  # validation.csv's columns (runs.py owns the file)


def still_config(config: dict) -> dict:
    """``config`` with every wind off (steady, turbulence, gusts, per-flight draws)."""
    c = copy.deepcopy(config)
    w = c["wind"]
    w.update(steady=[0.0, 0.0, 0.0], turbulence="none", gust=[0.0, 0.0, 0.0],
             random_speed=[0.0, 0.0], random_gust=0.0, random_vertical=[0.0, 0.0],
             turbulence_scale=1.0)
    return c


def wind_flights_config(config: dict) -> dict:
    """The config of the validation's wind flights (``episode.validation_wind``): the full wind,
    or with ``"top"`` every draw's steady speed at the top of ``wind.random_speed`` (the same
    random numbers are drawn, so directions and gusts are those of ``"draws"``)."""
    if config["episode"]["validation_wind"] != "top":
        return config
    c = copy.deepcopy(config)
    top = float(c["wind"]["random_speed"][1])
    c["wind"]["random_speed"] = [top, top]
    return c


def first_generation(config: dict) -> int:
    """The first generation (1-based, completed) that is validated: the curriculum's end."""
    c = config["curriculum"]
    return min(max(1, c["wind_from"] + c["ramp_generations"]), config["generations"])


def due(config: dict, generation: int) -> bool:
    """Whether the mean after ``generation`` completed generations is validated: from the
    curriculum's end every ``validate_every`` generations, and at the last one."""
    first, every = first_generation(config), config["episode"]["validate_every"]
    return generation >= first and \
        ((generation - first) % every == 0 or generation == config["generations"])


@dataclasses.dataclass
class ValidationRow:
    generation: int
    score: float
    still: float
    wind: float
    still_airtime_s: float  # the shortest flight of each condition
    wind_airtime_s: float

    def array(self, kept: bool) -> np.ndarray:
        return np.array([self.generation, self.score, self.still, self.wind,
                         self.still_airtime_s, self.wind_airtime_s, float(kept)])


class Validator:
    """The fixed validation flights of one training run (module docstring)."""

    def __init__(self, config: dict, model: mujoco.MjModel):
        ep = config["episode"]
        n = ep["validation_flights"]
        full = copy.deepcopy(config)
        full["episode"].update(seconds=ep["validation_seconds"], evaluations=n)
        seed = int(np.random.SeedSequence(int(config["seed"]), spawn_key=(_STREAM,))
                   .generate_state(1)[0])
        self.config = config
        self.seed = seed
        self.spec = cfg.network_spec(config)
        self.task = cfg.task(config)
        self.ranges = wings.command_ranges(model)
        self.sets = [(c, variation.Conditions.draw(c, model, seed, 1))
                     for c in (still_config(full), wind_flights_config(full))]
        self.evaluator = make_evaluator(config, model, n)

    def due(self, generation: int) -> bool:
        """Whether the mean after ``generation`` completed generations is validated."""
        return due(self.config, generation)

    def score(self, genome: np.ndarray, generation: int) -> ValidationRow:
        net = MLP.from_genomes(np.asarray(genome)[None], self.spec, self.ranges)
        fitness, airtime = [], []
        for c, plan in self.sets:
            result = episode(self.evaluator, net, c, self.seed, plan)
            f = variation.aggregate(self.task.fitness(result), plan, self.config)
            fitness.append(float(f[0]) if np.isfinite(f[0]) else -np.inf)
            airtime.append(float(np.min(result.airtime)))
        return ValidationRow(generation, float(np.mean(fitness)), fitness[0], fitness[1],
                             airtime[0], airtime[1])

    def close(self) -> None:
        getattr(self.evaluator, "close", lambda: None)()
