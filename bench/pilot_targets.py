"""Issue 20's target tests for a pilot (``tombo fly``'s flights, ``tombo.pilot.fly``).

    .venv/bin/python bench/pilot_targets.py runs/pilot-seed0 [--quick] [--out FILE.json]

Each test flies the controller from its path's first point, level, at rest, in random drag,
with held-out seeds (``SEED``, not a training seed's stream):

- ``eight``: a figure of eight 8 m x 4 m at 1 m/s for 60 s at 10 m, still air (target: path
  RMS <= 0.5 m, 0 % upside down);
- ``helix``: a climbing helix, radius 2 m, 1 m/s around, climbing 0.1 m/s, 60 s (the same);
- ``eight_wind``: the figure of eight in a 2 m/s wind from a direction the pilot preset never
  trains in (blowing towards 180 degrees; it trains in -135..135) with its own turbulence
  (target: path RMS <= 1 m);
- ``station_wind``: station keeping at the start point for 300 s in a 3 m/s wind (towards 180
  degrees) with its own turbulence and a 3 m/s 1 - cos gust across it at 100 s, 2 s long
  (target: horizontal RMS <= 1 m, altitude RMS <= 0.3 m);
- ``hover``: still-air hover at the start point for 300 s (target: horizontal RMS <= 0.3 m);
- ``straight_V``: straight level paths at V = 0.25, 0.5, 1, 1.5, 2 m/s for 20 s, still air
  (where the flyer can follow and where not: path RMS and airtime per speed).

Each test also reports ``heading_rate``: the mean |net change of heading| over 1 s windows of
the airborne flight [rad/s] (report section 9's circling figure; the eight turns at ~0.4 rad/s
on average, a hover at ~0). The two that hold a point (``hover``, ``station_wind``) report
``speed_m_s`` too: the RMS of the ground speed over the airborne frames after the first
``SETTLE`` s, each a mean over ``SPEED_WINDOW`` (``window_speed``): a hover at rest has ~0, one
that flies tight circles round its point the speed it circles at (``bench/hover_drift.py``).

``--quick`` shortens every flight to a fifth (a smoke run, not the targets). Prints one JSON
object; the speed limit of ``tombo fly`` is lifted (``max_speed`` is not checked here).

    .venv/bin/python bench/pilot_targets.py --table targets0.json targets1.json ...

prints the markdown table of those results (one column per file, in the order given): each
cell the airtime, the path RMS (horizontal / altitude RMS), "met" or "missed" against the
issue's target (``TARGETS``), and the count of files that meet each target.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from tombo import paths, pilot
from tombo.io import check_writable, write_text
from tombo.wind import Gust, WindConfig
from tombo_experiments.dragonfly import heading_rate

SEED = 20_001  # the held-out test seed (random drag points, turbulence)
SETTLE = 5.0  # [s] the start (from rest at the point) left out of ``speed_m_s``
SPEED_WINDOW = 0.25  # [s] the path task's velocity window: several beats, the wobble averaged
UNSEEN = np.radians(180.0)  # a wind direction outside the pilot preset's -135..135 degrees


def _wind(speed: float, gust: float = 0.0, at: float = 100.0) -> WindConfig:
    steady = (speed * np.cos(UNSEEN), speed * np.sin(UNSEEN), 0.0)
    across = (-np.sin(UNSEEN) * gust, np.cos(UNSEEN) * gust, 0.0)
    gusts = (Gust(across, at, 2.0),) if gust else ()
    return WindConfig(steady=steady, turbulence="wind" if speed else "none", gusts=gusts)


# issue 20's targets per test: (what it asks, the check on one test's result); a flight must
# also stay up the whole test
TARGETS = {
    "eight": ("path RMS <= 0.5 m, 0 % upside down",
              lambda r: r["path_rmse_m"] <= 0.5 and r["upside_down_fraction"] == 0.0),
    "helix": ("path RMS <= 0.5 m, 0 % upside down",
              lambda r: r["path_rmse_m"] <= 0.5 and r["upside_down_fraction"] == 0.0),
    # "the same in a 2 m/s wind": the eight's 0 % upside down with a path RMS of 1 m
    "eight_wind": ("path RMS <= 1 m, 0 % upside down",
                   lambda r: r["path_rmse_m"] <= 1.0 and r["upside_down_fraction"] == 0.0),
    "station_wind": ("horizontal RMS <= 1 m, altitude RMS <= 0.3 m",
                     lambda r: r["horizontal_rmse_m"] <= 1.0 and r["altitude_rmse_m"] <= 0.3),
    "hover": ("horizontal RMS <= 0.3 m", lambda r: r["horizontal_rmse_m"] <= 0.3),
}
LABELS = {"eight": "figure of eight 8 x 4 m, 1 m/s, {s} s", "helix": "climbing helix, {s} s",
          "eight_wind": "the eight in a 2 m/s wind (unseen direction), its turbulence, {s} s",
          "station_wind": "station keeping {s} s, 3 m/s wind, its turbulence, 3 m/s gust",
          "hover": "still-air hover {s} s"}  # {s}: the tests' durations, as flown (--quick)
HOLDS = ("station_wind", "hover")  # the tests that hold a point: their speed_m_s


def met(name: str, r: dict) -> bool | None:
    """Whether one test's result ``r`` meets its target (None: the test has none)."""
    if name not in TARGETS:
        return None
    return r["airtime_s"] >= r["duration_s"] - 1e-6 and TARGETS[name][1](r)


def table(files: list[str]) -> str:
    """The markdown table of the results in ``files`` (module docstring)."""
    results = []
    for f in files:
        with open(f) as fh:
            results.append(json.load(fh)["tests"])
    order = [name for name, _, _ in tests(1.0)]  # the tests' own order, then any others
    seen = dict.fromkeys(n for r in results for n in r)
    names = [n for n in order if n in seen] + [n for n in seen if n not in order]
    head = ["test", "target", *[f"`{f}`" for f in files], "met"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for name in names:
        cells, count, ran = [], 0, 0
        for r in results:
            if name not in r:
                cells.append("")
                continue
            x, ok = r[name], met(name, r[name])
            ran += 1
            count += bool(ok)
            verdict = "" if ok is None else (", met" if ok else ", missed")
            cells.append(f"{x['airtime_s']:.1f} s, {x['path_rmse_m']:.2f} m "
                         f"({x['horizontal_rmse_m']:.2f} / {x['altitude_rmse_m']:.3f}){verdict}")
        label = LABELS.get(name, name.replace("_", ", ").replace("straight, ", "straight, level, ")
                           + (" m/s, {s} s" if name.startswith("straight") else ""))
        flown = sorted({r[name]["duration_s"] for r in results if name in r})
        label = label.format(s="/".join(f"{d:g}" for d in flown))
        target = TARGETS[name][0] if name in TARGETS else ""
        lines.append("| " + " | ".join([label, target, *cells,
                                        f"{count} of {ran}" if name in TARGETS else ""]) + " |")
    lines.append("| commands at a limit, fewest-most of the tests | | " + " | ".join(
        "{:.0%}-{:.0%}".format(min(x["command_limit_fraction"] for x in r.values()),
                               max(x["command_limit_fraction"] for x in r.values()))
        for r in results) + " | |")
    lines.append("| heading rate in the hover [rad/s] | | " + " | ".join(
        f"{r['hover']['heading_rate']:.1f}" if "hover" in r else "" for r in results) + " | |")
    if any("speed_m_s" in r.get("hover", {}) for r in results):  # (files before it: none)
        lines.append("| ground speed in the hover, RMS [m/s] (at rest: 0) | | " + " | ".join(
            f"{r['hover']['speed_m_s']:.2f}" if "speed_m_s" in r.get("hover", {}) else ""
            for r in results) + " | |")
    return "\n".join(lines)


def window_speed(time: np.ndarray, xy: np.ndarray, window: float = SPEED_WINDOW) -> float:
    """The RMS of the horizontal speed [m/s] of positions ``xy`` (N, 2) at the uniform ``time``
    (N,), each speed the mean over ``window`` (in whole frames); 0 for too short a record."""
    time, xy = np.asarray(time, dtype=np.float64), np.asarray(xy, dtype=np.float64)
    if len(time) < 2:
        return 0.0
    dt = float(np.median(np.diff(time)))
    k = max(1, int(round(window / dt)))
    if len(xy) <= k:
        return 0.0
    chords = ((xy[k:] - xy[:-k]) ** 2).sum(axis=1)
    return float(np.sqrt(np.mean(chords)) / (k * dt))


def checked(parser: argparse.ArgumentParser, sources, out) -> list[pilot.Pilot]:
    """The pilots ``sources`` prepared (``tombo.pilot.prepare``) and ``out`` checked writable,
    before any flight; one that cannot be used exits 2 naming it and why (``parser.exit``)."""
    try:
        ready = [pilot.prepare(s) for s in sources]
        if out:
            check_writable(out)
    except ValueError as e:  # tombo's ConfigError, RunError and OutputError
        parser.exit(2, f"{parser.prog}: {e}\n")
    return ready


def tests(scale: float):
    still = WindConfig()
    hold = 300.0 * scale
    point = paths.FlightPath(np.array([0.0, hold]), np.array([[0.0, 0.0, 10.0]] * 2), "hold")
    yield "eight", paths.figure_eight(seconds=60.0 * scale), still
    yield "helix", paths.helix(seconds=60.0 * scale), still
    yield "eight_wind", paths.figure_eight(seconds=60.0 * scale), _wind(2.0)
    yield "station_wind", point, _wind(3.0, 3.0, at=hold / 3)
    yield "hover", point, still
    for v in (0.25, 0.5, 1.0, 1.5, 2.0):
        yield f"straight_{v:g}", paths.straight((0, 0, 10), v, 0.0, 20.0 * scale), still


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilot", nargs="?")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", default="", help="comma-separated test names")
    parser.add_argument("--out", default=None)
    parser.add_argument("--table", nargs="+", metavar="JSON", default=None,
                        help="print the markdown table of these results instead")
    args = parser.parse_args()
    if args.table:
        try:
            text = table(args.table)
        except OSError as e:
            parser.exit(2, f"{parser.prog}: cannot read {e.filename} ({e.strerror})\n")
        except (ValueError, KeyError, TypeError):
            parser.exit(2, f"{parser.prog}: --table takes the files that --out wrote; one of "
                        f"{', '.join(args.table)} is not one\n")
        print(text)
        return 0
    if not args.pilot:
        parser.error("give a pilot (a run directory or controller file), or --table JSON ...")
    only = {s for s in args.only.split(",") if s}
    known = [name for name, _, _ in tests(1.0)]
    if only - set(known):
        parser.error(f"--only: unknown test {', '.join(sorted(only - set(known)))}; the tests: "
                     f"{', '.join(known)}")
    (ready,) = checked(parser, [args.pilot], args.out)
    results = {"pilot": args.pilot, "flown_as": ready.how, "seed": SEED, "tests": {}}
    for name, path, wind in tests(0.2 if args.quick else 1.0):
        if only and name not in only:
            continue
        began = time.perf_counter()
        report, traj = pilot.fly(ready, path, seed=SEED, wind=wind, frame_dt=0.02)
        keep = ("airtime_s", "path_rmse_m", "path_max_m", "horizontal_rmse_m",
                "altitude_rmse_m", "upside_down_fraction", "command_limit_fraction")
        results["tests"][name] = {**{k: round(report[k], 4) for k in keep},
                                  "heading_rate": round(heading_rate(traj,
                                                                     report["airtime_s"]), 2),
                                  "duration_s": report["duration_s"],
                                  "wall_s": round(time.perf_counter() - began, 1)}
        if name in HOLDS:
            frames = (traj.time > SETTLE) & (traj.time <= report["airtime_s"])
            results["tests"][name]["speed_m_s"] = round(
                window_speed(traj.time[frames], traj.qpos[frames, :2]), 3)
        print(name, results["tests"][name], file=sys.stderr, flush=True)
    text = json.dumps(results, indent=2)
    print(text)
    if args.out:
        write_text(args.out, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
