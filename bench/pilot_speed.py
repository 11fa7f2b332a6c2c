"""How fast a pilot flies when asked, and what it commands on the way (issue 20).

    .venv/bin/python bench/pilot_speed.py runs/pilot-seed0 [more pilots ...] [--out FILE.json]
        [--speeds 0,1,3] [--moving]

Flies each pilot on straight level paths of 20 s in still air (``bench/pilot_targets.py``'s
held-out seed, random drag), asked for each speed of ``SPEEDS``, and measures it while it holds
the path's height: until it is first ``LOST_M`` below or above the path's altitude (or the
path ends), over the last ``WINDOW`` s of that time but never the first ``SETTLE`` s (the start
from rest). Over that window: the speed along the path (the horizontal distance made good
along the path's direction over the time), the mean horizontal distance from the path's
point, the body's mean pitch (nose down positive, the angle of its x axis below the horizon,
as ``bench/forward_trim.py`` holds it) and tilt (body up from world up), the mean drive power
per body mass, and each command's mean over the four wings with the share of wing-steps at a
limit of its range (within ``testflight.LIMIT_TOLERANCE`` of it). A flight that holds the
height for less than ``SETTLE`` + 1 s has no window (its figures null). Each pilot's top
training speed (``tombo.pilot.speed_limit``, what ``tombo fly`` allows) is printed beside it.
Beside ``bench/forward_trim.py``'s open-loop trims (the stroke and pitch a steady flight at
each airspeed needs, the body held), it says whether a pilot that falls short of a speed is
held at a command's limit, or flies a stroke unlike the trims'. Prints one line per pilot and
speed; ``--out`` writes JSON. ``--speeds`` asks other speeds than ``SPEEDS``; ``--moving``
starts each flight at its path's speed, level along it (``tombo.pilot.start_state``), instead
of at rest: whether a pilot holds a speed it is already flying, apart from reaching it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from pilot_targets import SEED, checked  # noqa: E402
from tombo import paths, pilot, wings  # noqa: E402
from tombo.io import write_text  # noqa: E402
from tombo.testflight import LIMIT_TOLERANCE  # noqa: E402
from tombo.wind import WindConfig  # noqa: E402

SPEEDS = (0.0, 1.0, 1.5, 2.0, 3.0)  # [m/s] asked along the path (0: a hover at the start)
SECONDS = 20.0  # [s] each path's duration
WINDOW = 10.0  # [s] measured: the last of the time the flight holds the path's height
SETTLE = 5.0  # [s] the start from rest, never measured
LOST_M = 1.0  # [m] off the path's altitude: the flight has lost its height (falling, or worse)
ALTITUDE = 10.0  # [m] the paths' height


def pitch_and_tilt(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pitch (nose down positive: body x's angle below the horizon) and tilt (body z from
    world z) [deg] of unit quaternions (N, 4) w, x, y, z."""
    w, x, y, z = np.asarray(quat, dtype=np.float64).T
    x_down = -2.0 * (x * z - w * y)  # minus world z of body x
    z_up = 1.0 - 2.0 * (x * x + y * y)  # world z of body z
    return (np.degrees(np.arcsin(np.clip(x_down, -1.0, 1.0))),
            np.degrees(np.arccos(np.clip(z_up, -1.0, 1.0))))


def held_window(time: np.ndarray, airtime: float, off: np.ndarray) -> tuple[float, np.ndarray]:
    """How long a flight holds its path's height, and the control steps measured: ``time``
    (T,) each control step's end, ``off`` (T,) the altitude less the path's (NaN once down).
    The height is held to the last step before the first one ``LOST_M`` or more off (or
    after the touch at ``airtime``; to the path's end if never); the steps are those of the
    last ``WINDOW`` s of that time after the first ``SETTLE`` s, none where the height is held
    for less than ``SETTLE`` + 1 s."""
    lost = (time > airtime + 1e-9) | ~(np.abs(off) < LOST_M)
    first = int(np.argmax(lost)) if lost.any() else len(time)
    held = float(time[first - 1]) if first > 0 else 0.0
    if held < SETTLE + 1.0:
        return held, np.zeros(0, dtype=int)
    return held, np.flatnonzero((time > max(SETTLE, held - WINDOW)) & (time <= held))


def fly_straight(ready: pilot.Pilot, speed: float, moving: bool = False) -> dict:
    """One straight level path at ``speed``: the figures of the module docstring (``moving``:
    the flight starts at the path's speed along it instead of at rest)."""
    path = paths.straight((0.0, 0.0, ALTITUDE), speed, 0.0, SECONDS)
    flown = pilot.flight(ready, path, seed=SEED, wind=WindConfig(), threads=1, frame_dt=0.02,
                         moving=moving)
    result, model = flown.result, flown.model
    ranges = wings.command_ranges(model)
    t = result.time
    held, steps = held_window(t, float(result.airtime[0]),
                              result.altitude[0] - result.target[0, :, 2])
    row = {"asked_m_s": speed, "airtime_s": float(result.airtime[0]), "held_s": held}
    names = wings.commands(model)
    if not len(steps):  # nothing measured: null in the JSON
        return {**row, **dict.fromkeys(("along_m_s", "from_point_m", "pitch_deg", "tilt_deg",
                                        "power_w_per_kg")),
                "commands": dict.fromkeys(names), "at_limit": dict.fromkeys(names)}
    h = result.horizontal[0]
    way = np.array([np.cos(path.heading()), np.sin(path.heading())])
    along = float((h[steps[-1]] - h[steps[0]]) @ way / (t[steps[-1]] - t[steps[0]]))
    from_point = np.linalg.norm(h[steps] - result.target[0, steps, :2], axis=1).mean()
    traj = result.trajectories[0]
    frames = (traj.time > t[steps[0]] - 1e-9) & (traj.time <= held + 1e-9)
    pitch, tilt = pitch_and_tilt(traj.qpos[frames, 3:7])
    sent = result.commands[0, steps]  # (n, 4, K): fractions of each range
    lo, hi = ranges[..., 0], ranges[..., 1]
    at = (sent <= LIMIT_TOLERANCE) | (sent >= 1.0 - LIMIT_TOLERANCE)
    commands = lo + sent * (hi - lo)
    return {**row, "along_m_s": along, "from_point_m": float(from_point),
            "pitch_deg": float(pitch.mean()), "tilt_deg": float(tilt.mean()),
            "power_w_per_kg": float(np.nanmean(result.power[0, steps]) / result.body_mass),
            "commands": {n: float(commands[..., i].mean()) for i, n in enumerate(names)},
            "at_limit": {n: float(at[..., i].mean()) for i, n in enumerate(names)}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilots", nargs="+", help="run directories or controller files")
    parser.add_argument("--out", default=None, help="write the figures as JSON here")
    parser.add_argument("--speeds", default=None,
                        help=f"comma-separated speeds [m/s] (default {SPEEDS})")
    parser.add_argument("--moving", action="store_true",
                        help="start each flight at its path's speed (level, along it) "
                             "instead of at rest")
    args = parser.parse_args()
    try:
        speeds = SPEEDS if args.speeds is None else tuple(
            float(s) for s in args.speeds.split(","))
    except ValueError:
        parser.error(f"--speeds must be numbers separated by commas, got {args.speeds!r}")
    if any(not (np.isfinite(s) and s >= 0.0) for s in speeds):
        parser.error(f"--speeds must be >= 0, got {args.speeds!r}")
    out = {"seed": SEED, "seconds": SECONDS, "window_s": WINDOW, "settle_s": SETTLE,
           "lost_m": LOST_M, "start": "moving" if args.moving else "at rest", "pilots": {}}
    for source, ready in zip(args.pilots, checked(parser, args.pilots, args.out), strict=True):
        top = pilot.speed_limit(ready)[0]
        rows = []
        for speed in speeds:
            r = fly_straight(ready, speed, args.moving)
            rows.append(r)
            c, lim = r["commands"], r["at_limit"]
            head = (f"{source} (trained to {top:g} m/s) asked {speed:g} m/s: up "
                    f"{r['airtime_s']:.1f} s, at its height {r['held_s']:.1f} s")
            if r["along_m_s"] is None:
                print(f"{head}: lost its height before {SETTLE + 1.0:g} s", flush=True)
                continue
            print(f"{head}; {r['along_m_s']:.2f} m/s along the path, {r['from_point_m']:.2f} m "
                  f"from its point, pitch {r['pitch_deg']:.1f} deg, tilt {r['tilt_deg']:.1f} "
                  f"deg, {r['power_w_per_kg']:.1f} W/kg; frequency {c['frequency']:.1f} Hz, "
                  f"amplitude {c['amplitude']:.2f} rad ({lim['amplitude']:.0%} at a limit)",
                  flush=True)
        out["pilots"][str(source)] = {"trained_to_m_s": top, "speeds": rows}
    if args.out:
        write_text(args.out, json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
