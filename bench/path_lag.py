"""Where a pilot is off its path: behind or ahead, to the side, above or below.

    .venv/bin/python bench/path_lag.py runs/pilot-seed0 [runs/pilot-seed1 ...] [--out FILE.json]

Flies each pilot on ``bench/pilot_targets.py``'s still-air path tests (the figure of eight and
the climbing helix; its held-out seed and random drag) and splits the distance from the path's
point at each recorded frame after the first ``SETTLE`` seconds into three parts
(``track_errors``): along the path's horizontal velocity (negative: behind the point, a lag),
across it (positive: to the left of the way, so inside a turn to the left such as the
helix's) and vertical (positive: above). Prints one line per pilot and test, each part's mean
and standard deviation [m], the lag in seconds (the mean along-track offset over the path's
speed) and the drift of the along-track and vertical parts [m per minute] (``drift``: their
least-squares slope over the flight: an offset that keeps growing, a pilot a little slow or
a little low all along, rather than one that holds); ``--out`` writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from pilot_targets import SEED, checked, tests  # noqa: E402
from tombo import pilot  # noqa: E402
from tombo.io import write_text  # noqa: E402

SETTLE = 5.0  # [s] the start (from rest at the first point) left out
TESTS = ("eight", "helix")  # pilot_targets.tests' still-air paths, as flown there


def track_errors(position: np.ndarray, point: np.ndarray, velocity: np.ndarray):
    """``position - point`` (N, 3) split into along-track, cross-track (left positive) and
    vertical parts, (3, N), by the path's horizontal velocity (N, 3) at each point; where the
    path stands still (no horizontal velocity) the along and cross parts are NaN."""
    e = np.asarray(position, dtype=np.float64) - point
    v = np.asarray(velocity, dtype=np.float64)[:, :2]
    speed = np.linalg.norm(v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        tangent = v / speed[:, None]
    left = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    return np.stack([(e[:, :2] * tangent).sum(1), (e[:, :2] * left).sum(1), e[:, 2]])


def drift(time: np.ndarray, part: np.ndarray) -> float:
    """The least-squares slope of ``part`` (N,) over ``time`` (N,) [m per minute], NaN left
    out (0 with fewer than two points)."""
    ok = np.isfinite(part)
    if ok.sum() < 2:
        return 0.0
    return 60.0 * float(np.polyfit(time[ok], part[ok], 1)[0])


def measure(source, flights=None) -> dict:
    """Each test's along / cross / vertical mean and sd [m] and the lag [s] for one pilot (a
    run directory, controller file or prepared ``tombo.pilot.Pilot``); ``flights``: (name,
    path, wind) to fly instead of ``TESTS``. Where the path stands still (a hover) the along
    and cross parts, the lag and the along drift are None."""
    ready = source if isinstance(source, pilot.Pilot) else pilot.prepare(source)
    if flights is None:
        flights = [(name, path, wind) for name, path, wind in tests(1.0) if name in TESTS]
    out = {}
    for name, path, wind in flights:
        report, traj = pilot.fly(ready, path, seed=SEED, wind=wind, frame_dt=0.02)
        keep = (traj.time > SETTLE) & (traj.time <= report["airtime_s"])
        point, velocity = path.at(traj.time[keep])
        parts = track_errors(traj.qpos[keep, :3], point, velocity)
        speed = float(np.median(np.linalg.norm(velocity[:, :2], axis=1)))
        moves = speed > 0.0

        def figure(x, nd=4):
            return round(float(x), nd) if np.isfinite(x) else None

        out[name] = {"path_rmse_m": round(report["path_rmse_m"], 4),
                     **{f"{k}_mean_m": figure(np.nanmean(x)) if moves or k == "vertical" else None
                        for k, x in zip(("along", "cross", "vertical"), parts, strict=True)},
                     **{f"{k}_sd_m": figure(np.nanstd(x)) if moves or k == "vertical" else None
                        for k, x in zip(("along", "cross", "vertical"), parts, strict=True)},
                     "lag_s": figure(-np.nanmean(parts[0]) / speed, 3) if moves else None,
                     "along_drift_m_per_min": (round(drift(traj.time[keep], parts[0]), 3)
                                               if moves else None),
                     "vertical_drift_m_per_min": round(drift(traj.time[keep], parts[2]), 3)}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilots", nargs="+")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    ready = checked(parser, args.pilots, args.out)
    results = {}
    for source, flyer in zip(args.pilots, ready, strict=True):
        results[source] = measure(flyer)
        for name, r in results[source].items():
            print(f"{source} {name}: path RMS {r['path_rmse_m']:.2f} m; along "
                  f"{r['along_mean_m']:+.2f} (sd {r['along_sd_m']:.2f}), cross "
                  f"{r['cross_mean_m']:+.2f} ({r['cross_sd_m']:.2f}), vertical "
                  f"{r['vertical_mean_m']:+.2f} ({r['vertical_sd_m']:.2f}) m; lag "
                  f"{r['lag_s']:.2f} s; drift along {r['along_drift_m_per_min']:+.2f}, "
                  f"vertical {r['vertical_drift_m_per_min']:+.2f} m/min", flush=True)
    if args.out:
        write_text(args.out, json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
