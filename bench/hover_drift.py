"""What a pilot's still-air hover drift is made of: a standing offset, a slow wander, or a circle
that turns with the body.

    .venv/bin/python bench/hover_drift.py runs/pilot-seed0 [runs/pilot-seed1 ...] [--out FILE.json]

Flies each pilot on ``bench/pilot_targets.py``'s still-air hover test (300 s at its point, its
held-out seed and random drag) and splits the horizontal offset from the point over the
airborne frames after the first ``SETTLE`` seconds (``split``):

- ``rms_m``: the horizontal RMS over that window (the target is <= 0.3 m);
- ``mean_m``: the length of the offset's mean, a standing offset;
- ``slow_rms_m`` and ``fast_rms_m``: the RMS about that mean of the parts slower and faster than
  ``SLOW`` Hz (a split of the offset's spectrum: the two squared add up to the variance);
- ``spin_rad_s``: the heading's net rate over the window (positive: counterclockwise seen from
  above, as the offset's circles are signed), and ``turn_rate_rad_s`` the mean of its
  magnitude over ``TURN_WINDOW`` windows (``tombo_experiments.dragonfly.turn_rate``, as
  ``bench/pilot_targets.py``'s ``heading_rate``): a
  flyer that turns one way and then the other has a small spin and a large turn rate;
- ``circle_rad_s``: the signed angular frequency of the offset's strongest spectral line;
- ``spin_share``: the share of the offset's variance within ``BAND`` (a fraction) of the spin's
  rate, on the spin's side: a circle that turns with the body;
- ``heading_frame_mean_m``: the length of the offset's mean in the body's heading frame. An
  offset that the body carries round with it as it turns (a bias the body holds in its own
  frame) is constant there, so that this is its radius; an offset fixed on the ground averages
  out there when the body turns;
- ``speed_m_s``: the RMS of the body's horizontal speed, each a mean over ``SPEED_WINDOW``
  (the path task's velocity window: several beats, so that the beat's wobble averages out;
  ``pilot_targets.window_speed``, as that bench's ``speed_m_s``),
  and ``forward_speed_m_s`` and ``left_speed_m_s`` the means of its velocity in the heading
  frame (which way it flies). A hover at rest, spinning on the spot or not, has no speed; a
  flyer that flies at v while it turns at the rate w flies circles of radius v / w
  (``circle_radius_m``, from the turn rate; None without a turn): it circles instead of
  hovering.

Prints one line per pilot; ``--out`` writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from pilot_targets import SEED, SETTLE, checked, tests, window_speed  # noqa: E402
from tombo import pilot  # noqa: E402
from tombo.io import write_text  # noqa: E402
from tombo_experiments.dragonfly import headings, turn_rate  # noqa: E402

SLOW = 0.1  # [Hz] slower than this: a wander; faster: a circle or a wobble
BAND = 0.25  # the spin's band: within this fraction of its rate
TURN_WINDOW = 1.0  # [s]
FRAME_DT = 0.02  # [s] the frames measured (50 Hz: well above the circles, below the beat)


def split(time: np.ndarray, offset: np.ndarray, yaw: np.ndarray) -> dict:
    """The hover's horizontal ``offset`` (N, 2) from its point, sampled at the uniform ``time``
    (N,), with the body's unwrapped heading ``yaw`` (N,), split as the module says."""
    time = np.asarray(time, dtype=np.float64)
    e = np.asarray(offset, dtype=np.float64)
    yaw = np.asarray(yaw, dtype=np.float64)
    dt = float(np.median(np.diff(time)))
    z = e[:, 0] + 1j * e[:, 1]
    mean = z.mean()
    spectrum = np.fft.fft(z - mean)
    omega = 2 * np.pi * np.fft.fftfreq(len(z), dt)  # signed: positive turns counterclockwise
    power = np.abs(spectrum) ** 2 / len(z) ** 2  # sums to the variance about the mean
    slow = np.abs(omega) < 2 * np.pi * SLOW
    spin = float((yaw[-1] - yaw[0]) / (time[-1] - time[0]))
    turning = turn_rate(time, yaw, TURN_WINDOW)
    turning = 0.0 if np.isnan(turning) else turning
    near = (np.abs(omega - spin) <= BAND * abs(spin)) & (np.sign(omega) == np.sign(spin))
    variance = float(power.sum())
    turn = np.exp(-1j * yaw)  # world to heading frame
    frame = turn * z  # the offset in the heading frame
    velocity = (turn * np.gradient(z, time)).mean()  # the body's, in the heading frame
    speed = window_speed(time, e)
    return {"rms_m": float(np.sqrt(np.mean(np.abs(z) ** 2))),
            "mean_m": float(abs(mean)),
            "slow_rms_m": float(np.sqrt(power[slow].sum())),
            "fast_rms_m": float(np.sqrt(power[~slow].sum())),
            "spin_rad_s": spin,
            "turn_rate_rad_s": turning,
            "circle_rad_s": float(omega[np.argmax(power)]),
            "spin_share": float(power[near].sum() / variance) if variance > 0 else 0.0,
            "heading_frame_mean_m": float(abs(frame.mean())),
            "forward_speed_m_s": float(velocity.real),
            "left_speed_m_s": float(velocity.imag),
            "speed_m_s": speed,
            "circle_radius_m": speed / turning if turning > 0 else None}


def measure(source) -> dict:
    """``split`` of one pilot's hover test (a run directory, controller file or prepared
    ``tombo.pilot.Pilot``), with the test's own horizontal RMS and airtime."""
    ready = source if isinstance(source, pilot.Pilot) else pilot.prepare(source)
    ((_, path, wind),) = [t for t in tests(1.0) if t[0] == "hover"]
    report, traj = pilot.fly(ready, path, seed=SEED, wind=wind, frame_dt=FRAME_DT)
    keep = (traj.time > SETTLE) & (traj.time <= report["airtime_s"])
    point, _ = path.at(traj.time[keep])
    parts = split(traj.time[keep], traj.qpos[keep, :2] - point[:, :2],
                  headings(traj.body_quat[keep, 0]))
    return {"airtime_s": round(report["airtime_s"], 2),
            "test_horizontal_rmse_m": round(report["horizontal_rmse_m"], 4),
            **{k: None if v is None else round(v, 4) for k, v in parts.items()}}


def line(source: str, r: dict) -> str:
    """One pilot's figures, as printed."""
    return (f"{source}: hover RMS {r['rms_m']:.3f} m (the test's "
            f"{r['test_horizontal_rmse_m']:.3f} m); standing {r['mean_m']:.3f} m, slow "
            f"{r['slow_rms_m']:.3f} m, fast {r['fast_rms_m']:.3f} m; spin "
            f"{r['spin_rad_s']:+.2f} rad/s (turning {r['turn_rate_rad_s']:.2f}), strongest circle "
            f"{r['circle_rad_s']:+.2f} rad/s, {100 * r['spin_share']:.0f} % of the variance "
            f"near the spin; in the heading frame {r['heading_frame_mean_m']:.3f} m off; flying "
            f"{r['speed_m_s']:.2f} m/s ({r['forward_speed_m_s']:+.2f} forward, "
            f"{r['left_speed_m_s']:+.2f} left), circles of {r['circle_radius_m'] or 0:.2f} m")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pilots", nargs="+", help="run directories or controller files")
    parser.add_argument("--out", default=None, help="write the figures here as JSON")
    args = parser.parse_args()
    results = {}
    for source, ready in zip(args.pilots, checked(parser, args.pilots, args.out), strict=True):
        results[source] = measure(ready)
        print(line(source, results[source]), flush=True)
    if args.out:
        write_text(args.out, json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
