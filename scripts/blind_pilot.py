"""Write a path pilot moved, untrained, onto a network that does not see its altitude.

    .venv/bin/python scripts/blind_pilot.py runs/pilot-seed0 pilot-blind.npz

A pilot trained with the seed's altitude input (``network.altitude_scale`` 0.1) learnt its
paths near 10 m and flies a path at another altitude worse (docs/flight-paths.md, "The pilots
read their altitude"). ``tombo.pilot.blind`` moves it onto ``network.altitude_scale = 0``,
with the altitude input folded into its hidden biases at the altitude its task held (10 m):
the new controller commands at every altitude what the old one commands at 10 m. The
controller file it writes (``runs.save_controller``) holds the new genome and config, the
source's fitness and generation (the blind network was not scored itself), and in its meta
where it came from; ``tombo fly`` and ``tombo eval`` fly it as any other. A controller that
is not a path pilot, one already blind, or a missing or corrupt file is refused (exit 2), as
is an output that cannot be written or is the pilot itself.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tombo import config as cfg
from tombo import pilot, runs
from tombo.io import check_writable
from tombo.observations import PATH_SETS


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilot", help="a path pilot: a run directory or controller file")
    parser.add_argument("out", help="the controller file to write (.npz)")
    args = parser.parse_args(argv)
    try:
        if not args.out.endswith(".npz"):
            raise cfg.ConfigError(f"{args.out}: a controller file is a .npz; name it so")
        check_writable(args.out)
        ready = pilot.prepare(args.pilot)
        if Path(args.out).resolve() == Path(ready.controller["path"]).resolve():
            raise cfg.ConfigError(f"{args.out}: that is the pilot itself; write the blind one "
                                  "to another file")
        net = cfg.loads(ready.controller["config_toml"])["network"]
        if net["observations"] not in PATH_SETS:
            raise cfg.ConfigError(f"{args.pilot}: its network reads {net['observations']!r}, "
                                  "not a path set; give a path pilot (tombo train --preset pilot)")
        if net["altitude_scale"] == 0.0:
            raise cfg.ConfigError(f"{args.pilot}: its network does not see its altitude already "
                                  "(network.altitude_scale = 0); use it as it is")
    except ValueError as e:  # ConfigError, RunError, OutputError
        parser.exit(2, f"{parser.prog}: {e}\n")
    made = pilot.blind(ready)
    source = ready.controller
    meta = {**source["meta"], "blind_from": str(source["path"]),
            "blind_altitude_m": float(cfg.task(ready.config).target[2])}
    try:
        runs.save_controller(args.out, made.genome, cfg.dumps(made.config),
                             fitness=source["fitness"], generation=source["generation"],
                             extra=meta)
    except OSError as e:
        parser.exit(2, f"{parser.prog}: cannot write {args.out}: {e.strerror or e}\n")
    print(f"{args.out}: {made.how}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
