"""How long an open-loop trim holds once the body is let go (issue 20).

    .venv/bin/python bench/trim_departure.py trim.json [more.json ...] [--out FILE.json]

``bench/forward_trim.py`` finds trims with the body held: constant commands under which the
held body's mean acceleration is zero at an airspeed and a pitch. Whether a free flyer could
fly one depends also on its stability, which the held probe cannot see. Here each trim of the
given files is flown free: the body held as ``forward_trim.held`` holds it for ``WARM_S`` s of
beating (the servos' transients settle), then let go at the trim's pitch and airspeed, level
along world x, under the same constant commands, for up to ``FREE_S`` s. Printed per trim: the
time until the body's attitude is ``DEPART_DEG`` degrees from the trim's (the rotation angle
between the two orientations, yaw included), in seconds and in wing beats, and what it is doing
then (pitch change, forward speed and climb; for a trim that holds, the largest attitude
error and the velocities at the end). A trim that departs within a few beats is unstable and
needs a controller as fast as that; the hover's trim (airspeed 0) is the yardstick, since the
pilots do hold it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import forward_trim  # noqa: E402  (the held probe's model, held state and warm-up)
from pilot_speed import pitch_and_tilt  # noqa: E402
from tombo.io import OutputError, check_writable, write_text  # noqa: E402

FREE_S = 2.0  # [s] flown free at most
DEPART_DEG = 20.0  # [deg] the attitude's distance from the trim's that counts as departed


def commands(trim: dict) -> np.ndarray:
    """(4, 6) commands from a forward_trim record: left = right, the fore wings no lead."""
    c = trim["commands"]
    rows = []
    for pair, lead in (("fore", 0.0), ("hind", c["hind_lead_rad"])):
        w = c[pair]
        row = [c["frequency_hz"], w["amplitude"], w["offset"], w["attack_down"],
               w["attack_up"], lead]
        rows += [row, row]
    return np.array(rows)


def attitude_angle(q: np.ndarray, ref: np.ndarray) -> float:
    """The rotation angle [deg] between unit quaternions ``q`` and ``ref``."""
    return float(np.degrees(2.0 * np.arccos(min(1.0, abs(float(np.dot(q, ref)))))))


def depart(m: mujoco.MjModel, trim: dict) -> dict:
    """Fly ``trim`` free after the warm-up: the departure time and the state then."""
    speed = trim["speed_m_s"]
    d, q0, v0 = forward_trim.held_start(m, commands(trim), np.radians(trim["pitch_deg"]), speed)
    dt = m.opt.timestep
    for _ in range(int(round(forward_trim.WARM_S / dt))):
        mujoco.mj_step(m, d)
        d.qpos[:7], d.qvel[:6] = q0, v0
    ref = q0[3:7].copy()
    t, angle, largest = 0.0, 0.0, 0.0
    for k in range(1, int(round(FREE_S / dt)) + 1):
        mujoco.mj_step(m, d)
        t = k * dt
        angle = attitude_angle(d.qpos[3:7], ref)
        largest = max(largest, angle)
        if angle > DEPART_DEG or not np.all(np.isfinite(d.qpos)):
            break
    now_pitch = pitch_and_tilt(d.qpos[None, 3:7])[0][0]
    frequency = trim["commands"]["frequency_hz"]
    return {"speed_m_s": speed, "pitch_deg": trim["pitch_deg"], "residual_g": trim["residual_g"],
            "frequency_hz": frequency, "departed": angle > DEPART_DEG,
            "time_s": t, "beats": t * frequency, "attitude_deg": angle,
            "largest_attitude_deg": largest,
            "pitch_change_deg": float(now_pitch - trim["pitch_deg"]),
            "forward_m_s": float(d.qvel[0]), "climb_m_s": float(d.qvel[2])}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trims", nargs="+", help="bench/forward_trim.py --out files")
    parser.add_argument("--out", default=None, help="write the results as JSON here")
    args = parser.parse_args()
    trims = {}
    for path in args.trims:  # every file read, and the output checked, before the first flight
        try:
            trims[path] = list(json.loads(Path(path).read_text())["speeds"])
            for trim in trims[path]:  # every record as depart reads it
                commands(trim), float(trim["speed_m_s"]), float(trim["pitch_deg"])
        except OSError as e:
            parser.exit(2, f"{parser.prog}: cannot read {path} ({e.strerror})\n")
        except (ValueError, KeyError, TypeError):
            parser.exit(2, f"{parser.prog}: {path} is not a trim file\ngive files that "
                        "bench/forward_trim.py --out wrote\n")
    try:
        if args.out:
            check_writable(args.out)
    except OutputError as e:
        parser.exit(2, f"{parser.prog}: {e}\n")
    m = forward_trim.model()
    out = []
    for path in args.trims:
        for trim in trims[path]:
            r = {"file": path, **depart(m, trim)}
            out.append(r)
            what = (f"departs {DEPART_DEG:g} deg after {r['time_s']:.3f} s ({r['beats']:.1f} "
                    f"beats): pitch {r['pitch_change_deg']:+.1f} deg, forward "
                    f"{r['forward_m_s']:.2f} m/s, climb {r['climb_m_s']:+.2f} m/s"
                    if r["departed"] else
                    f"holds for {FREE_S:g} s (at most {r['largest_attitude_deg']:.1f} deg off; "
                    f"then forward {r['forward_m_s']:.2f} m/s, climb {r['climb_m_s']:+.2f} m/s)")
            print(f"{path}: {r['speed_m_s']:g} m/s at pitch {r['pitch_deg']:.1f} deg "
                  f"(residual {r['residual_g']:.1e} g): {what}", flush=True)
    if args.out:
        write_text(args.out, json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
