"""What any pilot could do in issue 20's wind tests: an ideal keeper with a top airspeed.

    .venv/bin/python bench/wind_envelope.py [--airspeeds 2.5,3,3.25,3.5,4] [--others 200]

``bench/pilot_targets.py``'s two wind tests, ``station_wind`` (hold the start point 300 s in a
3 m/s wind towards 180 degrees with its own turbulence and a 3 m/s gust across it at 100 s;
target: horizontal RMS <= 1 m) and ``eight_wind`` (the 8 m x 4 m figure of eight at 1 m/s for
60 s in a 2 m/s wind towards 180 degrees with its own turbulence; target: path RMS <= 1 m),
flown by ``tombo.probes.ideal_track``: a flyer that sees the wind, answers at once and flies
through the air at any horizontal velocity up to a top airspeed, always straight for the
target. It is off the target only while the wind (with the path's own velocity) outruns that
airspeed, and then by as little as any flyer of that top airspeed can be that holds the target
meanwhile (no lag, no acceleration limit; standing off upwind beforehand is measured in
docs/flight-paths.md). Each test is flown in the very horizontal wind of the pilot's test flight
(``pilot_targets.SEED``, the same series: seeds, control step) and in ``--others`` other series
of it (seeds from ``OTHER_SEED``). The anax flyer's top airspeed: ``bench/forward_trim.py``
(trims found up to 3.4 m/s, none at 3.5 m/s; docs/flight-paths.md). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tombo import config as cfg
from tombo import probes, sim

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pilot_targets  # noqa: E402  (the tests' paths and winds, as the pilots fly them)

OTHER_SEED = 9100  # the other series' seeds: sim.individual_seeds(OTHER_SEED, n)
TESTS = ("station_wind", "eight_wind")
TARGET_M = 1.0  # both tests' target: RMS <= 1 m
# station keeping aimed at a point this far upwind [m] (banking ground against the surges),
# at this top airspeed [m/s], on the test's series
STANDOFFS, STANDOFF_AIRSPEED = (1.0, 2.0, 4.0, 8.0), 3.5


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--airspeeds", default="2.5,3,3.25,3.5,4",
                        help="top airspeeds [m/s], comma-separated")
    parser.add_argument("--others", type=int, default=200, help="other wind series")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    airspeeds = [float(v) for v in args.airspeeds.split(",")]
    dt = cfg.load(preset="pilot")["episode"]["control_dt"]
    seeds = np.concatenate([sim.individual_seeds(pilot_targets.SEED, 1),
                            sim.individual_seeds(OTHER_SEED, args.others)])
    out = {"control_dt": dt, "test_seed": pilot_targets.SEED, "other_seed": OTHER_SEED,
           "others": args.others, "tests": {}}
    began = time.perf_counter()
    for name, path, wind in pilot_targets.tests(1.0):
        if name not in TESTS:
            continue
        steps = int(round(path.duration / dt))
        w = probes.horizontal_wind(wind, steps * dt, seeds, dt)
        target = path.at(np.arange(steps + 1) * dt)[0][:, :2]
        rows = []
        for v in airspeeds:
            rms, peak = probes.ideal_track(w, dt, v, target - target[0])
            other = rms[1:]
            rows.append({"airspeed": v, "test_rms_m": round(float(rms[0]), 3),
                         "test_max_m": round(float(peak[0]), 3),
                         "others_median_rms_m": round(float(np.median(other)), 3),
                         "others_p90_rms_m": round(float(np.percentile(other, 90)), 3),
                         "others_within_target": round(float(np.mean(other <= TARGET_M)), 3)})
            print(name, rows[-1], file=sys.stderr, flush=True)
        speed = np.linalg.norm(np.diff(target, axis=0) / dt - w[:, 0], axis=1)
        standoff = []  # aimed at a point upwind of the target, measured from the target
        if name == "station_wind":
            upwind = -np.asarray(wind.steady[:2]) / np.linalg.norm(wind.steady[:2])
            for d in STANDOFFS:
                aim = target - target[0] + d * upwind
                aim[0] = 0.0
                rms, _ = probes.ideal_track(w[:, :1], dt, STANDOFF_AIRSPEED, aim,
                                            reference=target - target[0])
                standoff.append({"upwind_m": d, "test_rms_m": round(float(rms[0]), 2)})
            print(name, "standoff", standoff, file=sys.stderr, flush=True)
        out["tests"][name] = {"seconds": steps * dt, "rows": rows, "standoff": standoff,
                              "test_airspeed_needed_p50_p95_max": [
                                  round(float(np.percentile(speed, q)), 2) for q in (50, 95, 100)]}
    out["wall_s"] = round(time.perf_counter() - began, 1)
    text = json.dumps(out, indent=2)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
