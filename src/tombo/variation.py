"""Training under variation (beyond the seed): each individual flies several flights per
generation, each from its own start and in its own wind, and one robust number sums them up.

    plan = Conditions.draw(config, model, generation_seed, population)
    result = evaluator.run(sim.Request(plan.controller(net), seconds, seeds=plan.seeds,
                                       start=plan.start, wind_draws=plan.wind_draws, ...))
    fitness = aggregate(task.fitness(result), plan, config)     # (population,)

Per generation K = ``episode.evaluations`` conditions are drawn (start state from ``[start]``,
steady wind and gust from ``wind.random_*``, random drag points and turbulence from their seeds)
and every individual flies all K: common random numbers, so that individuals are compared on the
same flights and selection sees their differences rather than the luck of the draw. The batch
holds population x K simulations, individual i's flight j at index i K + j. The config's own
wind (``[wind]`` steady, turbulence, gust) applies to every flight besides.

With every knob at its default (K = 1, no start variation, no random wind) this is the seed's
setting: the start keyframe, the generation's seeds, one flight.

Curriculum (``curriculum.wind_from`` = W, ``curriculum.ramp_generations`` = R): generation g
(counted from 0) trains in still air before W, then at the fraction min(1, (g + 1 - W) / R) of
the wind (turbulence intensity, random steady wind speeds, random gust; the config's own steady
wind and gust too), so that the first generations learn to fly at all before they learn to fly
in wind. The start variation applies from the first generation. W = R = 0: no curriculum.
A task that follows a path (``path``, ``forward``: ``tombo.tasks.path``) draws each condition's
path too, from the condition's start point, from a stream of its own (the other draws stay as
they are); the flights see it as their moving target (``Conditions.guide``).

With ``curriculum.ramp_position`` (station keeping, path following) the task's point weight w3
ramps in by the same fraction: the still-air generations learn to hover, then to hold the point
as the wind comes.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from tombo import paths, sim, tasks
from tombo.wind import WindDraws, draw_winds

_STREAM = 0x56415259  # "VARY": this module's random stream of a generation
_PATHS = 0x50415448  # "PATH": the paths' stream of a generation
PATH_TASKS = ("path", "forward")  # the tasks whose flights follow a path (Conditions.guide)


@dataclasses.dataclass(frozen=True)
class Start:
    """``[start]``: each flight's start, drawn per generation by ``draw_starts`` (seed: the
    same start every time)."""

    altitude_jitter: float = 0.0
    """[m] altitude uniform in model.start_altitude +- this."""
    tilt: float = 0.0
    """[rad] roll and pitch each uniform in +- this."""
    yaw: float = 0.0
    """[rad] heading uniform in +- this (3.14159: any heading)."""
    speed: float = 0.0
    """[m/s] initial velocity, uniform in a ball of this radius."""
    rate: float = 0.0
    """[rad/s] initial body rates, each uniform in +- this."""
    forward: float = 0.0
    """[m/s] initial velocity along the start's heading, level (beyond the seed: a flight that
    starts at a trim's airspeed, bench/forward_trim.py), added to ``speed``'s random one."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value < 0:
                raise ValueError(f"config key 'start.{f.name}' must be >= 0, got {value}")


@dataclasses.dataclass(frozen=True)
class Curriculum:
    """``[curriculum]``: beyond the seed (``at_generation``): still air before generation
    wind_from, then the wind ramps up over ramp_generations; both 0: none."""

    wind_from: int = 0
    """The first generation that meets any wind (0: from the start)."""
    ramp_generations: int = 0
    """Generations over which every wind (and a named turbulence) ramps from 0 to full."""
    ramp_position: bool = False
    """Station: the point's weight task.w3 ramps in with the wind (0 before wind_from), so
    that the still-air generations learn to hover first; false: the full w3 throughout."""

    def __post_init__(self):
        for key in ("wind_from", "ramp_generations"):
            if getattr(self, key) < 0:
                raise ValueError(f"config key 'curriculum.{key}' must be >= 0")


@dataclasses.dataclass(frozen=True)
class Conditions:
    population: int
    evaluations: int
    seeds: np.ndarray  # (P K,) the simulations' seeds (random drag points, turbulence)
    start: tuple[np.ndarray, np.ndarray] | None  # qpos (P K, nq), qvel (P K, nv)
    wind_draws: WindDraws | None
    # each simulation's path (tombo.paths.Guide), for the tasks that follow one (path, forward)
    guide: paths.Guide | None = None

    @property
    def size(self) -> int:
        return self.population * self.evaluations

    @classmethod
    def draw(cls, config: dict, model: mujoco.MjModel, seed: int, population: int) -> Conditions:
        k = config["episode"]["evaluations"]
        follows = config["task"]["name"] in PATH_TASKS
        if k == 1 and not varied(config) and not follows:  # the seed's setting: one flight each
            return cls(population, 1, sim.individual_seeds(seed, population), None, None)
        flight_seeds = sim.individual_seeds(seed, k)
        rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_STREAM,)))
        start = draw_starts(model, rng, k, config["start"])
        w = config["wind"]
        draws = None
        if _random_wind(w):
            seconds = config["episode"]["seconds"]
            draws = draw_winds(rng, k, speed=tuple(w["random_speed"]),
                               directions_deg=tuple(w["random_directions"]),
                               gust=w["random_gust"], gust_window=(0.0, max(seconds - 1.0, 0.0)),
                               vertical=tuple(w["random_vertical"]))
        guide = None
        if follows:  # the task's paths, from each flight's start point (their own stream)
            stream = np.random.default_rng(np.random.SeedSequence(int(seed),
                                                                  spawn_key=(_PATHS,)))
            seconds = config["episode"]["seconds"]
            task = tasks.from_section(config["task"])
            guide = paths.Guide.sample(task.paths(stream, start[0][:, :3], seconds),
                                       config["episode"]["control_dt"], seconds)
        tile = np.tile(np.arange(k), population)  # flight j of each individual: condition j
        return cls(population, k, flight_seeds[tile],
                   (start[0][tile], start[1][tile]),
                   None if draws is None else draws.take(tile),
                   None if guide is None else guide.take(tile))

    def controller(self, net):
        """The population's networks, each repeated for its K flights."""
        return net if self.evaluations == 1 else net.repeat(self.evaluations)


def at_generation(config: dict, generation: int) -> dict:
    """The config that generation ``generation`` trains with, after the curriculum."""
    c = config["curriculum"]
    start, ramp = c["wind_from"], c["ramp_generations"]
    if start <= 0 and ramp <= 0:
        return config
    f = min(1.0, max(0.0, (generation + 1 - start) / ramp)) if ramp > 0 else \
        float(generation >= start)
    if f >= 1.0:
        return config
    out = dict(config)
    if c["ramp_position"]:
        out["task"] = {**config["task"], "w3": config["task"]["w3"] * f}
    w = dict(config["wind"])
    w["random_speed"] = [v * f for v in w["random_speed"]]
    w["random_gust"] *= f
    w["random_vertical"] = [v * f for v in w["random_vertical"]]
    w["steady"] = [v * f for v in w["steady"]]
    w["gust"] = [v * f for v in w["gust"]]
    if f == 0.0:
        w["turbulence"] = "none"
    elif w["turbulence"] != "wind":  # (turbulence "wind" follows the winds ramped above)
        w["turbulence_scale"] = w["turbulence_scale"] * f
    out["wind"] = w
    return out


def varied(config: dict) -> bool:
    """Whether the config varies the start or the wind per flight."""
    return any(v > 0 for v in config["start"].values()) or _random_wind(config["wind"])


def _random_wind(w: dict) -> bool:
    return w["random_speed"][1] > 0 or w["random_gust"] > 0 or any(w["random_vertical"])


def draw_starts(model: mujoco.MjModel, rng: np.random.Generator, n: int,
                start: dict) -> tuple[np.ndarray, np.ndarray]:
    """``n`` start states around the model's start keyframe (``[start]`` of the config)."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "start")
    qpos = np.tile(model.key_qpos[key] if key >= 0 else model.qpos0, (n, 1))
    qvel = np.zeros((n, model.nv))
    qpos[:, 2] += rng.uniform(-1.0, 1.0, n) * start["altitude_jitter"]
    roll = rng.uniform(-1.0, 1.0, n) * start["tilt"]
    pitch = rng.uniform(-1.0, 1.0, n) * start["tilt"]
    yaw = rng.uniform(-1.0, 1.0, n) * start["yaw"]
    for i in range(n):  # yaw, then pitch, then roll (z-y-x)
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array([roll[i], pitch[i], yaw[i]]), "XYZ")
        qpos[i, 3:7] = quat
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    qvel[:, 0:3] = direction * (start["speed"] * np.cbrt(rng.uniform(0.0, 1.0, (n, 1))))
    qvel[:, 3:6] = rng.uniform(-1.0, 1.0, (n, 3)) * start["rate"]
    # along the heading (no draw: every other part of the start as without it)
    qvel[:, 0] += start["forward"] * np.cos(yaw)
    qvel[:, 1] += start["forward"] * np.sin(yaw)
    return qpos, qvel


def aggregate(fitness: np.ndarray, conditions: Conditions, config: dict) -> np.ndarray:
    """Each individual's K flights' fitness (P K,) -> one (P,): their mean or a low quantile
    (``episode.aggregate``, ``episode.quantile``); a failed flight (-inf) fails the individual."""
    f = np.asarray(fitness, dtype=np.float64).reshape(conditions.population,
                                                      conditions.evaluations)
    if conditions.evaluations == 1:
        return f[:, 0]
    with np.errstate(invalid="ignore"):
        if config["episode"]["aggregate"] == "quantile":
            out = np.quantile(f, config["episode"]["quantile"], axis=1)
        else:
            out = f.mean(axis=1)
    return np.where(np.isfinite(f).all(axis=1), out, -np.inf)


def per_individual(values: np.ndarray, conditions: Conditions, how=np.min) -> np.ndarray:
    """A (P K,) per-flight figure (airtime, ...) -> (P,) by ``how`` over each one's flights."""
    return how(np.asarray(values).reshape(conditions.population, conditions.evaluations), axis=1)
