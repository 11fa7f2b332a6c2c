"""Flying a controller along a path (``tombo fly``; beyond the seed).

    report, traj = pilot.fly("runs/pilot-seed0", paths.load("eight.csv"), wind=WindConfig())
    report["path_rmse_m"]

The flight starts at the path's first point, level, at rest, heading along the path (its first
horizontal motion, ``FlightPath.heading``), and lasts the path's duration unless told; the
controller sees the path's point at each control step as its moving target (``tombo.paths.Guide``).
What a controller does with the path depends on what it sees (``prepare``):

- a pilot (observations ``path`` or ``airspeed_path``) flies as it is;
- a station-keeping controller (``station``, ``airspeed_station``) is moved onto the matching
  path set (``tombo.controllers.ann.transfer``: the path's velocity inputs get zero weights)
  and keeps station at the path's point as it moves; where it is steered (``tombo steer``,
  ``network.steer_gain``) the path's velocity is fed forward besides (``MLP.steer``);
- a hover controller that sees its velocity (``velocity``, ``airspeed``) is steered along the
  path as ``tombo steer`` steers it to a point (gain ``steering.GAIN``, capped at
  ``steering.SPEED``), with the path's velocity fed forward;
- the seed's nine observations show neither the way nor the velocity: refused (ConfigError).

A path faster than the pilot was trained for (``speed_limit``) is refused before the flight.

The report (``fly``): ``airtime_s``; ``path_rmse_m`` and ``path_max_m``, the distance from the
path's point at the same time (RMS and max over the airborne control steps,
``tombo.tasks.path.path_metrics``); ``upside_down_fraction`` and ``command_limit_fraction`` as
``tombo eval`` (``tombo.testflight``); the altitude error from the path's altitude and the
horizontal distance from its point, RMS (``altitude_rmse_m``, ``horizontal_rmse_m``).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from tombo import config as cfg
from tombo import paths, runs, sim, steering, wings
from tombo.controllers.ann import MLP, transfer
from tombo.model import build_model_and_xml
from tombo.observations import PATH_SETS
from tombo.tasks.path import path_metrics
from tombo.testflight import CommandLimits, attitude_and_command_metrics

# a station set -> its path set; a hover set with velocities -> the path set it is steered on
PATH_SET = {"station": "path", "airspeed_station": "airspeed_path", "velocity": "path",
            "airspeed": "airspeed_path", **{s: s for s in PATH_SETS}}
PLANNED_POINTS_DT = 0.05  # [s] the planned path drawn beside the flight (export), 20 points/s
KEYS = ("airtime_s", "path_rmse_m", "path_max_m", "upside_down_fraction",
        "command_limit_fraction", "altitude_rmse_m")


@dataclasses.dataclass(frozen=True)
class Pilot:
    """A controller ready to fly a path: its genome and config on a path set, and how."""

    genome: np.ndarray
    config: dict
    controller: dict  # runs.load_controller's
    how: str  # what was done to it, for the announcement


def prepare(source) -> Pilot:
    """The controller file or run directory ``source`` as a path pilot (module docstring);
    ConfigError for a controller that cannot follow a path, RunError for a bad file."""
    controller = runs.load_controller(source)
    config = cfg.loads(controller["config_toml"])
    net = config["network"]
    seen = net["observations"]
    if seen not in PATH_SET:
        raise cfg.ConfigError(
            f"{controller['path']}: its network reads observations {seen!r}, which show "
            "neither the way nor its velocity, so it cannot follow a path\ntrain a pilot "
            "(tombo train --preset pilot), or give a controller that sees its velocity")
    new_net = {**net, "observations": PATH_SET[seen]}
    if seen == PATH_SET[seen]:
        how = "a path pilot"
    elif seen in ("station", "airspeed_station"):
        how = ("a station keeper, keeping station at the path's moving point" +
               (" with the path's velocity fed forward" if net["steer_gain"] > 0 else ""))
    else:
        new_net.update(steer_gain=steering.GAIN, steer_speed=steering.SPEED)
        how = (f"a hover controller, steered along the path (as tombo steer: "
               f"{steering.GAIN:g}/s, at most {steering.SPEED:g} m/s towards the point, the "
               "path's velocity fed forward)")
    new = cfg.loads(cfg.dumps({**config, "network": new_net}))
    genome = transfer(controller["genome"], cfg.network_spec(config), cfg.network_spec(new))
    return Pilot(genome, new, controller, how)


def blind(ready: Pilot) -> Pilot:
    """``ready`` moved, untrained, onto a network that does not see its altitude
    (``network.altitude_scale = 0``): ``transfer`` folds the altitude input into the hidden
    biases at its task's target altitude, so that it commands there what it commands now, and
    at any other altitude what it commands there (docs/flight-paths.md, "The pilots read their
    altitude"). A pilot already blind is returned as it is."""
    if ready.config["network"]["altitude_scale"] == 0.0:
        return ready
    task = cfg.task(ready.config)
    altitude = float(task.target[2])
    config = cfg.loads(cfg.dumps({**ready.config,
                                  "network": {**ready.config["network"], "altitude_scale": 0.0}}))
    genome = transfer(ready.genome, cfg.network_spec(ready.config), cfg.network_spec(config),
                      altitude=altitude)
    return Pilot(genome, config, ready.controller,
                 f"{ready.how}, blind to its altitude (held at {altitude:g} m)")


def speed_limit(pilot: Pilot) -> tuple[float, str]:
    """The fastest path [m/s] the pilot is flown along, and why: a path pilot's top training
    speed (``task.path_speed``, ``forward_speed``); otherwise its steering's cap."""
    task = cfg.task(pilot.config)
    if hasattr(task, "top_speed"):
        return task.top_speed, (f" (the fastest this pilot was trained on, its task "
                                f"{task.name}'s speed)")
    cap = pilot.config["network"]["steer_speed"]
    return cap, " (the speed its steering commands at most, network.steer_speed)"


def start_state(model: mujoco.MjModel, path: paths.FlightPath,
                moving: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """qpos (1, nq), qvel (1, nv): the start keyframe moved to the path's first point, turned
    to the path's heading about world z (level as the keyframe), at rest; ``moving``: with the
    path's velocity at its start instead (a flight already at the path's speed, for probes:
    ``tombo fly`` starts at rest)."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "start")
    qpos = (model.key_qpos[key] if key >= 0 else model.qpos0).copy()
    yaw = path.heading()
    turn = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, turn, qpos[3:7])
    qpos[0:3] = path.start
    qpos[3:7] = quat
    qvel = np.zeros((1, model.nv))
    if moving:
        qvel[0, :3] = path.at(0.0)[1][0]
    return qpos[None], qvel


@dataclasses.dataclass(frozen=True)
class Flight:
    """One flight along a path (``flight``): the simulation's result, the command-limit
    counter it flew through, the model, how long it was flown [s] and in which wind."""

    result: sim.Result
    counted: CommandLimits
    model: mujoco.MjModel
    seconds: float
    wind: object  # tombo.wind.WindConfig


def flight(pilot: Pilot, path: paths.FlightPath, *, duration: float | None = None,
           drag: str = "random", seed: int = 0, wind=None, threads: int | None = None,
           record: bool = True, frame_dt: float = 0.004, progress=None,
           moving: bool = False) -> Flight:
    """Fly ``pilot`` along ``path`` (``fly``'s arguments): the flight, before its report;
    ``moving``: from the path's start velocity instead of rest (``start_state``)."""
    config = {**pilot.config, "air": {**pilot.config["air"], "mode": drag}}
    seconds = path.duration if duration is None else float(duration)
    model, xml = build_model_and_xml(cfg.model_config(config))
    spec = cfg.network_spec(config)
    net = MLP.from_genomes(pilot.genome[None], spec, wings.command_ranges(model))
    counted = CommandLimits(net, wings.command_ranges(model))
    control_dt = config["episode"]["control_dt"]
    evaluator = sim.Evaluator(model, 1, threads=threads, control_dt=control_dt, model_xml=xml)
    wind = cfg.wind_config(config) if wind is None else wind
    guide = paths.Guide.sample([path], evaluator.control_dt, seconds)
    result = evaluator.run(counted, seconds, seed=seed, wind=wind,
                           start=start_state(model, path, moving), target=guide,
                           record=[0] if record else [], frame_dt=frame_dt,
                           stop_on_touch=True, progress=progress)
    return Flight(result, counted, model, seconds, wind)


def fly(pilot: Pilot, path: paths.FlightPath, *, duration: float | None = None,
        drag: str = "random", seed: int = 0, wind=None, threads: int | None = None,
        record: bool = True, frame_dt: float = 0.004, progress=None):
    """Fly ``pilot`` along ``path`` for ``duration`` (default the path's): the report (module
    docstring) and the recorded trajectory (None unless ``record``). ``wind`` default: the
    pilot's training config's."""
    flown = flight(pilot, path, duration=duration, drag=drag, seed=seed, wind=wind,
                   threads=threads, record=record, frame_dt=frame_dt, progress=progress)
    result, counted, seconds, wind = flown.result, flown.counted, flown.seconds, flown.wind
    metrics = {**path_metrics(result), **attitude_and_command_metrics(result, counted.shares)}
    airborne = (result.time <= result.airtime[0] + 1e-9) & np.isfinite(result.altitude[0])
    dz = (result.altitude[0] - result.target[0, :, 2])[airborne]
    dh = np.linalg.norm(result.horizontal[0] - result.target[0, :, :2], axis=1)[airborne]

    def rms(x):
        return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")

    report = {"airtime_s": float(result.airtime[0]),
              **{k: float(metrics[k][0]) for k in KEYS[1:5]},
              "altitude_rmse_m": rms(dz), "horizontal_rmse_m": rms(dh),
              "duration_s": seconds, "path": path.name, "path_duration_s": path.duration,
              "controller": str(pilot.controller["path"]), "flown_as": pilot.how,
              "drag": drag, "seed": seed, "wind": dataclasses.asdict(wind),
              "failed": int(result.failed.sum())}
    traj = None
    if record:
        traj = result.trajectories[0]
        # the whole path, however long the flight
        t = np.r_[np.arange(0.0, path.duration, PLANNED_POINTS_DT), path.duration]
        traj.meta.update({"controller": str(pilot.controller["path"]), "drag": drag,
                          "duration_s": seconds, "eval_seed": seed,
                          "wind": dataclasses.asdict(wind), "preset": pilot.config["preset"],
                          "controller_checksum": pilot.controller["checksum"],
                          "planned_path": {"name": path.name, "t": [float(x) for x in t],
                                           "points": path.at(t)[0].round(6).tolist()},
                          **{k: report[k] for k in KEYS}})
    return report, traj
