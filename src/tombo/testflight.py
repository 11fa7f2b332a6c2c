"""Testing a trained controller the way the seed did (§4.2): in random drag, for long.

    report = evaluate_controller("runs/paper-12-seed0", duration=120, drag="random")
    report["airtime_s"], report["altitude_rmse_m"], report["mean_up_dot"]

The controller file carries its training config; the test rebuilds the same model with the
chosen drag mode, flies ``episodes`` independent flights (each its own random drag points and
turbulence, from ``seed``) until each touches the ground or the duration ends, and reports per
flight: airtime, altitude error (RMS and max) and mean uprightness over the airborne part.
The wind is the training config's unless given.

Also per flight, over its airborne control steps (those that end before the touch, as for the
other keys): ``upside_down_fraction``, the share with body up . world up < 0 (after each
control step), and ``command_limit_fraction``, the share of the commands (each wing's
frequency, amplitude and twist at each control step, as clipped to their ranges) within
``LIMIT_TOLERANCE`` of the range's width from either end (a sigmoid output below 0.01 or above
0.99: its pre-activation beyond +-4.6; a clipped output's beyond +-1.96); a bang-bang
controller scores near 1, a smooth one near 0. The wrapper that counts them passes the
commands on unchanged. And the tilt, the angle of body up from world up (arccos of body up .
world up) after each airborne control step: ``tilt_mean_deg`` and its 95th percentile
``tilt_p95_deg``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tombo import config as cfg
from tombo import runs, sim, wings
from tombo.controllers.ann import MLP
from tombo.io import OutputError
from tombo.model import build_model_and_xml
from tombo.tasks.hover import flight_metrics as hover_metrics

# per flight: tasks.hover.flight_metrics, attitude_and_command_metrics, power_metrics
KEYS = ("airtime_s", "altitude_rmse_m", "altitude_max_error_m", "mean_up_dot", "drift_rms_m",
        "drift_max_m", "upside_down_fraction", "command_limit_fraction", "tilt_mean_deg",
        "tilt_p95_deg", "power_w_per_kg_mean", "power_w_per_kg_peak")
LIMIT_TOLERANCE = 0.01  # a command within 1 % of its range's width from an end is at the limit


class CommandLimits:
    """A controller wrapper that records, per control step, each simulation's share of
    commands at a limit of their range (``LIMIT_TOLERANCE``); the commands pass unchanged."""

    def __init__(self, controller, ranges: np.ndarray):
        self.controller = controller
        self.observations = getattr(controller, "observations", "seed")
        self.velocity_filter = getattr(controller, "velocity_filter", 0.0)
        self.offset_filter = getattr(controller, "offset_filter", 0.0)
        self.lo, self.hi = ranges[..., 0], ranges[..., 1]  # (4, 3)
        self.shares: list[np.ndarray] = []  # (P,) per control step

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        commands = self.controller(obs)
        c = np.clip(np.asarray(commands, dtype=np.float64), self.lo, self.hi)  # as sim applies
        band = LIMIT_TOLERANCE * (self.hi - self.lo)
        at = (c - self.lo <= band) | (self.hi - c <= band)
        self.shares.append(at.mean(axis=(1, 2)))
        return commands


def _airborne(result: sim.Result) -> np.ndarray:
    """(P, T): the control steps that end before each flight's touch (as flight_metrics)."""
    return result.time[None, :] <= result.airtime[:, None] + 1e-9


def attitude_and_command_metrics(result, shares) -> dict[str, np.ndarray]:
    """``upside_down_fraction``, ``command_limit_fraction`` and the tilt (the angle of body up
    from world up, arccos of body up . world up, in degrees: ``tilt_mean_deg`` and the 95th
    percentile ``tilt_p95_deg``), each (P,) over each flight's airborne control steps;
    ``shares`` (T, P) from :class:`CommandLimits` (NaN with no airborne step)."""
    airborne = _airborne(result) & np.isfinite(result.altitude)
    n = airborne.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        upside = (airborne & (result.up_dot < 0.0)).sum(axis=1) / n
        limit = np.where(airborne, np.asarray(shares).T, 0.0).sum(axis=1) / n
    tilt = np.degrees(np.arccos(np.clip(result.up_dot, -1.0, 1.0)))
    flights = list(zip(tilt, airborne, strict=True))
    mean = np.array([np.mean(t[a]) if a.any() else np.nan for t, a in flights])
    p95 = np.array([np.percentile(t[a], 95) if a.any() else np.nan for t, a in flights])
    return {"upside_down_fraction": upside, "command_limit_fraction": limit,
            "tilt_mean_deg": mean, "tilt_p95_deg": p95}


def evaluate_controller(path, *, duration: float = 120.0, drag: str = "random", seed: int = 0,
                        wind=None, episodes: int = 1, threads: int | None = None,
                        trajectory: str | None = None, frame_dt: float = 0.004,
                        progress=None) -> dict:
    """``progress``: called with the simulated time after each control step (sim.Evaluator)."""
    if duration <= 0 or episodes < 1:
        raise cfg.ConfigError("--duration must be > 0 and --episodes >= 1")
    controller = runs.load_controller(path)
    config = cfg.loads(controller["config_toml"])
    config["air"]["mode"] = drag
    model, model_xml = build_model_and_xml(cfg.model_config(config))
    spec = cfg.network_spec(config)
    genomes = np.repeat(controller["genome"][None], episodes, axis=0)
    net = MLP.from_genomes(genomes, spec, wings.command_ranges(model))
    wind = wind if wind is not None else cfg.wind_config(config)
    evaluator = sim.Evaluator(model, episodes, threads=threads,
                              control_dt=config["episode"]["control_dt"], model_xml=model_xml)
    target = cfg.task(config).target
    counted = CommandLimits(net, wings.command_ranges(model))
    result = evaluator.run(counted, duration, seed=seed, wind=wind, stop_on_touch=True,
                           target=target, record=[0] if trajectory else [], frame_dt=frame_dt,
                           progress=progress)
    metrics = {**hover_metrics(result, target[2], target[:2]), **power_metrics(result),
               **attitude_and_command_metrics(result, counted.shares)}
    per = {k: [float(v) for v in metrics[k]] for k in KEYS}
    report = {k: float(np.median(metrics[k])) for k in KEYS}
    report.update({
        "controller": str(controller["path"]),
        "generation": controller["generation"],
        "training_fitness": controller["fitness"],
        "drag": drag,
        "duration_s": duration,
        "episodes": episodes,
        "seed": seed,
        "failed": int(result.failed.sum()),
        "per_episode": per,
    })
    if trajectory:
        report["trajectory"] = str(trajectory)
        traj = result.trajectories[0]
        traj.meta.update({"controller": str(controller["path"]), "drag": drag,
                          "duration_s": duration, "eval_seed": seed,
                          "wind": dataclasses.asdict(wind), "preset": config["preset"],
                          "controller_checksum": controller["checksum"]})
        try:  # (after the flight: an error writing it carries the results)
            traj.save(trajectory)
        except OSError as e:
            error = OutputError(f"cannot write {trajectory} ({e.strerror or e}); the flight's "
                                "results are above\nchoose another --save-trajectory path")
            error.report = report
            raise error from None
    return report


def format_report(r: dict) -> str:
    head = (f"{r['controller']} (generation {r['generation']}, training fitness "
            f"{r['training_fitness']:.1f}), {r['episodes']} flight(s) of up to "
            f"{r['duration_s']:g} s in {r['drag']} drag:")
    median = " (median)" if r["episodes"] > 1 else ""
    lines = [head,
             f"  airtime          {r['airtime_s']:8.2f} s{median}",
             f"  altitude RMSE    {r['altitude_rmse_m']:8.3f} m",
             f"  altitude max err {r['altitude_max_error_m']:8.3f} m",
             f"  mean up . z      {r['mean_up_dot']:8.3f}",
             f"  tilt             {r['tilt_mean_deg']:8.1f} deg mean, "
             f"{r['tilt_p95_deg']:.1f} deg 95th percentile",
             f"  drift RMS / max  {r['drift_rms_m']:8.3f} / {r['drift_max_m']:.3f} m "
             "(horizontal, from the target point)",
             f"  upside down      {r['upside_down_fraction']:8.3f} of the airtime",
             f"  commands at a limit {r['command_limit_fraction']:5.3f}",
             f"  failed           {r['failed']:8d}"]
    if "trajectory" in r:
        lines.append(f"  trajectory: {r['trajectory']}")
    return "\n".join(lines)


def power_metrics(result: sim.Result) -> dict[str, np.ndarray]:
    """Per flight, over its airborne control steps (as the other keys): the wing drives' mean
    mechanical power per body mass [W/kg] (tombo.wings' positive work, integrated at every
    physics step; ``sim.Result.power``) and its peak, the largest mean over one control step."""
    power = np.where(_airborne(result), result.power, np.nan) / result.body_mass
    with np.errstate(all="ignore"):
        return {"power_w_per_kg_mean": np.nanmean(power, axis=1),
                "power_w_per_kg_peak": np.nanmax(power, axis=1)}
