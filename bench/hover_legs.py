"""How still a training's hover legs hold their point: the random paths a pilot config draws,
their held segments (a leg of speed 0, the settle at the start) with and without
``task.path_stops``.

    .venv/bin/python bench/hover_legs.py [--config examples/pilot_refine.toml] [--paths 400]

Draws ``--paths`` random paths as the config's path task draws them (``PathTask.paths``: its
legs, speeds, turns, climbs and share of hover legs; each ``episode.seconds`` long, from one
start point, seed ``--seed``), and over each held segment (two equal points in a row) samples
the path's point every 10 ms: the largest distance from the held point and the largest speed.
With the Catmull-Rom velocities a held segment between moving ones takes its neighbours'
tangents at its ends (``tombo.paths``), so its point swings out and back; with stops it stands
still (the closed forms: ``tests/test_paths.py``). Prints the median, 90th percentile and
largest over the hover legs and over the settles, for both; ``--out`` writes them as JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from tombo import config as cfg
from tombo import paths
from tombo.io import OutputError, check_writable, write_text
from tombo.tasks import from_section

DT = 0.01  # [s] the held segment's samples


def swings(path) -> list[tuple[bool, float, float]]:
    """(the settle?, largest offset [m], largest speed [m/s]) of each held segment of ``path``."""
    out = []
    for k in np.flatnonzero(paths.held(path.points)):
        n = int(round((path.t[k + 1] - path.t[k]) / DT)) + 1
        s = np.linspace(path.t[k], path.t[k + 1], n) - path.t[0]
        pos, vel = path.at(s)
        out.append((bool(k == 0), float(np.linalg.norm(pos - path.points[k], axis=1).max()),
                    float(np.linalg.norm(vel, axis=1).max())))
    return out


def summary(values) -> dict[str, float]:
    a = np.asarray(values, dtype=np.float64)
    return {"median": round(float(np.median(a)), 4), "p90": round(float(np.percentile(a, 90)), 4),
            "max": round(float(a.max()), 4)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="examples/pilot_refine.toml")
    ap.add_argument("--paths", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    if not 1 <= args.paths <= 100_000:
        print(f"hover_legs.py: --paths {args.paths}: give 1 to 100000", file=sys.stderr)
        return 2
    try:
        if args.out:
            check_writable(args.out)
        config = cfg.load("pilot", args.config)
        task = from_section(config["task"])
    except (OSError, ValueError, OutputError) as err:
        print(f"hover_legs.py: {err}", file=sys.stderr)
        return 2
    if task.name != "path":
        print(f"hover_legs.py: {args.config}: task {task.name!r} draws no random paths "
              "(task.name = \"path\")", file=sys.stderr)
        return 2
    seconds = float(config["episode"]["seconds"])
    starts = np.tile([0.0, 0.0, task.target_altitude], (args.paths, 1))
    rows = {}
    for stops in (False, True):
        drawn = dataclasses.replace(task, path_stops=stops).paths(
            np.random.default_rng(args.seed), starts, seconds)
        held = [r for p in drawn for r in swings(p)]
        row = {"stops": stops}
        for name, settle in (("hover_legs", False), ("settle", True)):
            part = [r for r in held if r[0] == settle]
            row[name] = ({"count": len(part), "offset_m": summary([r[1] for r in part]),
                          "speed_m_s": summary([r[2] for r in part])} if part else
                         {"count": 0})
        rows["stops" if stops else "swings"] = row
        for name in ("hover_legs", "settle"):
            r = row[name]
            if r["count"]:
                print(f"{'stops ' if stops else 'swings'} {name:10s} {r['count']:5d}: offset "
                      f"median/p90/max {r['offset_m']['median']:.3f} / {r['offset_m']['p90']:.3f}"
                      f" / {r['offset_m']['max']:.3f} m, speed {r['speed_m_s']['median']:.3f} / "
                      f"{r['speed_m_s']['p90']:.3f} / {r['speed_m_s']['max']:.3f} m/s")
    if args.out:
        write_text(args.out, json.dumps({"config": args.config, "paths": args.paths,
                                         "seed": args.seed, "seconds": seconds, **rows},
                                        indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
