"""Whether a pilot flies a path at another altitude as it flies it at 10 m.

    .venv/bin/python bench/path_altitude.py runs/pilot-seed0 [runs/pilot-seed1 ...] [--out F.json]

The climbing helix of ``bench/pilot_targets.py`` climbs 6 m in its minute, from 10 to 16 m. A
pilot that reads its altitude (the seed's input 4, ``network.altitude_scale`` > 0) sees at
16 m what it never saw in training, whose paths stay near 10 m. This flies each pilot on
``flights()``: the helix as the test flies it, the same helix level at 10 m and level at
16 m, the figure of eight at 10 m, 4 m higher and 8 m lower (at 2 m), the helix from 2 m
instead of 10 m, and a hover at 10 m and at 14 m (still air, the held-out seed and random
drag of ``bench/pilot_targets.py``; 60 s each), and splits the
distance from the path's point as ``bench/path_lag.py`` does (its ``measure``). Prints each
flight's path RMS, its mean vertical and along-track offsets [m] and drifts [m per minute];
``--out`` writes ``path_lag.measure``'s figures as JSON.

``--blind`` flies each pilot a second time moved, without training, onto a network that does
not see its altitude (``tombo.pilot.blind``: ``network.altitude_scale = 0``, the altitude input
folded into the hidden biases at the altitude its task held, 10 m): the same pilot at 10 m,
and everywhere as it is at 10 m. Its figures are under the key ``PILOT (blind)``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from path_lag import measure  # noqa: E402
from pilot_targets import checked  # noqa: E402
from tombo import paths, pilot  # noqa: E402
from tombo.io import write_text  # noqa: E402
from tombo.wind import WindConfig  # noqa: E402

SECONDS = 60.0
HIGHER = 4.0  # [m] the eight and the hover flown again this much higher
LOWER = 8.0  # [m] the eight and the helix flown again this much lower: at 2 m, where
# docs/blender.md puts a dragonfly's shot (1-3 m above a floor)


def raised(path: paths.FlightPath, dz: float) -> paths.FlightPath:
    """``path`` moved up by ``dz`` [m]."""
    return paths.FlightPath(path.t, path.points + [0.0, 0.0, dz], f"{path.name}, {dz:+g} m")


def hold(altitude: float) -> paths.FlightPath:
    """A hover at (0, 0, ``altitude``) for ``SECONDS``."""
    return paths.FlightPath(np.array([0.0, SECONDS]), np.array([[0.0, 0.0, altitude]] * 2),
                            f"hover at {altitude:g} m")


def flights() -> list[tuple[str, paths.FlightPath, WindConfig]]:
    """The flights (name, path, still air): the test's helix, it level at 10 and at 16 m, the
    eight and the hover at 10 m and ``HIGHER`` m higher, the eight and the helix ``LOWER`` m
    lower."""
    eight = paths.figure_eight(seconds=SECONDS)
    top = 10.0 + 0.1 * SECONDS  # where the test's helix ends (paths.helix: 0.1 m/s)
    return [(name, path, WindConfig()) for name, path in (
        ("helix", paths.helix(seconds=SECONDS)),
        ("helix_level_10", paths.helix(climb=0.0, seconds=SECONDS)),
        (f"helix_level_{top:g}", paths.helix(climb=0.0, altitude=top, seconds=SECONDS)),
        ("eight_10", eight), (f"eight_{10 + HIGHER:g}", raised(eight, HIGHER)),
        (f"eight_{10 - LOWER:g}", raised(eight, -LOWER)),
        (f"helix_from_{10 - LOWER:g}", raised(paths.helix(seconds=SECONDS), -LOWER)),
        ("hover_10", hold(10.0)), (f"hover_{10 + HIGHER:g}", hold(10.0 + HIGHER)))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilots", nargs="+", help="run directories or controller files")
    parser.add_argument("--out", default=None, help="write the figures as JSON here")
    parser.add_argument("--blind", action="store_true",
                        help="also fly each pilot moved onto altitude_scale 0, untrained")
    args = parser.parse_args()
    pilots = []
    for source, ready in zip(args.pilots, checked(parser, args.pilots, args.out), strict=True):
        pilots.append((source, ready))
        made = pilot.blind(ready) if args.blind else ready
        if made is not ready:  # (blind returns a pilot already blind as it is)
            pilots.append((f"{source} (blind)", made))
    results = {}
    for source, ready in pilots:
        results[source] = measure(ready, flights())
        for name, r in results[source].items():
            along = ("" if r["along_mean_m"] is None else
                     f"; along {r['along_mean_m']:+.2f} m, drift "
                     f"{r['along_drift_m_per_min']:+.2f} m/min")
            print(f"{source} {name}: path RMS {r['path_rmse_m']:.2f} m; vertical "
                  f"{r['vertical_mean_m']:+.2f} m, drift {r['vertical_drift_m_per_min']:+.2f} "
                  f"m/min{along}", flush=True)
    if args.out:
        write_text(args.out, json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
