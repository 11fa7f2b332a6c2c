"""How much the dragonfly can climb and sink: its reserve against vertical wind.

    .venv/bin/python bench/lift_margin.py [--fmax 40 50 60]

Flies the model (in still air, uniform drag, from 100 m) with constant commands on every wing
and prints the vertical speed after 0.5 - 1 s and the uprightness at 1 s:

- strokes at the top of the command range (frequency fmax, amplitude 1.2 rad) with several
  twists: the most the dragonfly can climb;
- no strokes: how fast it can sink (its terminal speed, wings flat or feathered).

Set beside the vertical turbulence of a wind test (moderate Dryden: sigma_w = 1.54 m/s at 10 m,
time constant L_w / V = 5 s at 2 m/s), these bound what any controller can hold: a downdraft
faster than the best climb carries the dragonfly down with it. ``--fmax`` widens the frequency
range beyond the model's 40 Hz (a what-if; the model file stays as it is).
"""

from __future__ import annotations

import argparse

import numpy as np

import tombo  # noqa: F401  (loads the plugins)
from tombo import sim, wings
from tombo.model import WINGS, build_spec


def model_with(fmax: float):
    spec = build_spec(start_altitude=100.0)
    for w in WINGS:
        spec.actuator(f"{w}_frequency").ctrlrange = [0.0, fmax]
    return spec.compile()


def climb(model, command) -> tuple[float, float]:
    """Vertical speed [m/s] between 0.5 and 1 s, and body up . world up at 1 s."""
    r = sim.evaluate(wings.constant(model, *command), 1.0, model=model, population=1)
    z = r.altitude[0]
    return float((z[99] - z[49]) / 0.5), float(r.up_dot[0, 99])


def sink(model, twist: float) -> float:
    """Terminal sink speed [m/s] without strokes (after 3 to 4 s of falling)."""
    r = sim.evaluate(wings.constant(model, 0.0, 0.0, twist), 4.0, model=model, population=1)
    z = r.altitude[0]
    return float(-(z[399] - z[299]) / 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fmax", type=float, nargs="+", default=[40.0])
    args = parser.parse_args()
    print("| strokes | twist [rad] | climb speed 0.5-1 s [m/s] | up . z at 1 s |")
    print("| --- | --- | --- | --- |")
    for fmax in args.fmax:
        model = model_with(fmax)
        for twist in (1.0, 1.2, 1.35, 1.5):
            v, up = climb(model, (fmax, 1.2, twist))
            print(f"| {fmax:g} Hz, 1.2 rad | {twist:g} | {v:+.2f} | {up:.2f} |")
    model = model_with(40.0)
    for twist in (0.0, 1.5):
        print(f"no strokes, twist {twist:g} rad: sinks at {sink(model, twist):.2f} m/s")


if __name__ == "__main__":
    main()
