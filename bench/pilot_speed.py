"""How fast a pilot flies when asked, and what it commands on the way (issue 20).

    .venv/bin/python bench/pilot_speed.py runs/pilot-seed0 [more pilots ...] [--out FILE.json]

Flies each pilot on straight level paths of 20 s in still air (``bench/pilot_targets.py``'s
held-out seed, random drag), asked for each speed of ``SPEEDS``, and over the last ``WINDOW`` s
(or the ``WINDOW`` s before a fall) measures: the ground speed (the horizontal distance flown
over the time), the mean distance behind the path's point, the body's mean pitch (nose down
positive, the angle of its x axis below the horizon, as ``bench/forward_trim.py`` holds it)
and tilt (body up from world up), the mean drive power per body mass, and each command's mean
over the four wings with the share of control steps at a limit of its range (within
``testflight.LIMIT_TOLERANCE`` of it). Beside ``bench/forward_trim.py``'s open-loop trims (the
frequency, amplitude and pitch that a steady flight at each airspeed needs), it says whether a
pilot that falls short of a speed is held at a command's limit or its muscle budget, or flies
a slower stroke than the trim's. Prints one line per pilot and speed; ``--out`` writes JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from pilot_targets import SEED  # noqa: E402
from tombo import config as cfg  # noqa: E402
from tombo import paths, pilot, sim, wings  # noqa: E402
from tombo.controllers.ann import MLP  # noqa: E402
from tombo.io import write_text  # noqa: E402
from tombo.model import build_model_and_xml  # noqa: E402
from tombo.testflight import LIMIT_TOLERANCE  # noqa: E402
from tombo.wind import WindConfig  # noqa: E402

SPEEDS = (0.0, 1.0, 1.5, 2.0, 3.0)  # [m/s] asked along the path (0: a hover at the start)
SECONDS = 20.0  # [s] each path's duration
WINDOW = 10.0  # [s] measured: the last of the flight (the start from rest left out)
ALTITUDE = 10.0  # [m] the paths' height


class Recorder:
    """A controller wrapper that keeps the first flight's commands (clipped to their ranges,
    as the simulation applies them) at every control step; the commands pass unchanged."""

    def __init__(self, controller, ranges: np.ndarray):
        self.controller = controller
        self.observations = controller.observations
        self.velocity_filter = controller.velocity_filter
        self.lo, self.hi = ranges[..., 0], ranges[..., 1]
        self.commands: list[np.ndarray] = []

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        commands = self.controller(obs)
        self.commands.append(np.clip(np.asarray(commands, dtype=np.float64)[0],
                                     self.lo, self.hi))
        return commands


def pitch_and_tilt(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pitch (nose down positive: body x's angle below the horizon) and tilt (body z from
    world z) [deg] of unit quaternions (N, 4) w, x, y, z."""
    w, x, y, z = np.asarray(quat, dtype=np.float64).T
    x_down = -2.0 * (x * z - w * y)  # minus world z of body x
    z_up = 1.0 - 2.0 * (x * x + y * y)  # world z of body z
    return (np.degrees(np.arcsin(np.clip(x_down, -1.0, 1.0))),
            np.degrees(np.arccos(np.clip(z_up, -1.0, 1.0))))


def fly_straight(ready: pilot.Pilot, speed: float) -> dict:
    """One straight level path at ``speed``: the figures of the module docstring."""
    config = {**ready.config, "air": {**ready.config["air"], "mode": "random"}}
    model, xml = build_model_and_xml(cfg.model_config(config))
    ranges = wings.command_ranges(model)
    net = Recorder(MLP.from_genomes(ready.genome[None], cfg.network_spec(config), ranges),
                   ranges)
    evaluator = sim.Evaluator(model, 1, threads=1, control_dt=config["episode"]["control_dt"],
                              model_xml=xml)
    path = paths.straight((0.0, 0.0, ALTITUDE), speed, 0.0, SECONDS)
    guide = paths.Guide.sample([path], evaluator.control_dt, SECONDS)
    result = evaluator.run(net, SECONDS, seed=SEED, wind=WindConfig(),
                           start=pilot.start_state(model, path), target=guide, record=[0],
                           frame_dt=0.02, stop_on_touch=True)
    end = min(SECONDS, float(result.airtime[0]))
    t = result.time
    steps = np.flatnonzero((t > end - WINDOW) & (t <= end))
    h = result.horizontal[0]
    flown = np.linalg.norm(h[steps[-1]] - h[steps[0]]) / (t[steps[-1]] - t[steps[0]])
    behind = np.linalg.norm(h[steps] - result.target[0, steps, :2], axis=1).mean()
    traj = result.trajectories[0]
    frames = (traj.time > end - WINDOW) & (traj.time <= end)
    pitch, tilt = pitch_and_tilt(traj.qpos[frames, 3:7])
    commands = np.array(net.commands)[steps]  # (n, 4, K)
    band = LIMIT_TOLERANCE * (net.hi - net.lo)
    at = (commands - net.lo <= band) | (net.hi - commands <= band)
    names = wings.commands(model)
    return {"asked_m_s": speed, "airtime_s": float(result.airtime[0]),
            "ground_speed_m_s": float(flown), "behind_m": float(behind),
            "pitch_deg": float(pitch.mean()), "tilt_deg": float(tilt.mean()),
            "power_w_per_kg": float(np.nanmean(result.power[0, steps]) / result.body_mass),
            "commands": {n: float(commands[..., i].mean()) for i, n in enumerate(names)},
            "at_limit": {n: float(at[..., i].mean()) for i, n in enumerate(names)}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilots", nargs="+", help="run directories or controller files")
    parser.add_argument("--out", default=None, help="write the figures as JSON here")
    args = parser.parse_args()
    out = {"seed": SEED, "seconds": SECONDS, "window_s": WINDOW, "pilots": {}}
    for source in args.pilots:
        ready = pilot.prepare(source)
        rows = []
        for speed in SPEEDS:
            r = fly_straight(ready, speed)
            rows.append(r)
            c, lim = r["commands"], r["at_limit"]
            print(f"{source} asked {speed:g} m/s: up {r['airtime_s']:.1f} s, flown "
                  f"{r['ground_speed_m_s']:.2f} m/s, {r['behind_m']:.2f} m behind, pitch "
                  f"{r['pitch_deg']:.1f} deg, tilt {r['tilt_deg']:.1f} deg, "
                  f"{r['power_w_per_kg']:.1f} W/kg; frequency {c['frequency']:.1f} Hz, "
                  f"amplitude {c['amplitude']:.2f} rad ({lim['amplitude']:.0%} at a limit)",
                  flush=True)
        out["pilots"][str(source)] = rows
    if args.out:
        write_text(args.out, json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
