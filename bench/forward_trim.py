"""Can the anax flyer fly forward at all? An open-loop trim search, body held (issue 20).

    .venv/bin/python bench/forward_trim.py [--speeds 0,1,2,3] [--evals 1500] [--out F.json]

The question a pilot's training cannot answer when it fails: does a steady forward flight at V
m/s exist within the flyer's command ranges and its muscle budget, or is the failure the
search's? For each airspeed V the body is held at a pitch theta (nose down positive) moving at
V along its heading in still air (uniform drag: the training's), its free joint's position and
velocity reset after every physics step, while the wings beat under constant commands
(left = right; fore and hind pairs each their amplitude, stroke offset, attack down and up; one
frequency; the hind wings' lead). The free joint's accelerations that MuJoCo computes at the
held state, averaged over two whole beats after ``WARM_S`` s of beating, are what the free
flyer would feel on average: a trim is a set of commands and a pitch with zero mean
acceleration (forward, vertical, and pitch; left-right symmetry zeroes the rest).

CMA-ES (pycma; from the last speed's trim and from the preset's trim stroke) searches the 10
commands (as fractions of their ranges) and the pitch for the least mean-square residual
``a_x^2 + a_z^2 + (L alpha_y)^2`` (``L`` = ``PITCH_ARM`` m turns the pitch acceleration into
one of the wing tips' size). Prints one JSON object per speed: the
residual (in g), the commands and pitch found, the mean drive power per body mass [W/kg] over
the beats. A residual near zero means a trim exists (an ideal periodic controller could fly
there); a large one at every restart means none was found (not a proof that none exists).
It is a probe, not the pilot: a trained controller must also stabilise the trim, which this
open-loop stroke does not.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import mujoco
import numpy as np

from tombo import config as cfg
from tombo import wings
from tombo.model import build_model

WARM_S = 0.15  # [s] of beating before the average (the hinges' servo transients settle)
PITCH_ARM = 0.02  # [m] ~ a wing's length: pitch acceleration -> a tip's linear acceleration
MAX_PITCH = np.radians(60.0)  # the pitch searched: +- this (nose down positive)
G = 9.81


def model():
    return build_model(cfg.model_config(cfg.load(preset="dragonfly")))


def commands_from(x: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """10 fractions in (0, 1) -> commands (4, 6): [frequency, fore amplitude, offset, attack
    down, attack up, hind the same four, hind lead]; left = right, the fore wings no lead."""
    lo, hi = ranges[..., 0], ranges[..., 1]
    frac = np.zeros((4, 6))
    frac[:, 0] = x[0]
    frac[:2, 1:5] = x[1:5]
    frac[2:, 1:5] = x[5:9]
    frac[2:, 5] = x[9]
    c = lo + frac * (hi - lo)
    c[:2, 5] = 0.0
    return c


def held_start(m, commands: np.ndarray, pitch: float, speed: float):
    """A new MjData beating ``commands`` (4, 6) with the body at the held state: pitched
    ``pitch`` [rad] nose down about body y, moving level at ``speed`` along world x (its
    heading); and that state's free-joint qpos (7,) and qvel (6,), to reset it to."""
    d = mujoco.MjData(m)
    d.ctrl[wings.actuator_ids(m).ravel()] = commands.ravel()
    q0 = d.qpos[:7].copy()
    q0[3:7] = [np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0]  # about body y: nose down
    v0 = np.zeros(6)
    v0[0] = speed  # along the heading (world x), level
    d.qpos[:7], d.qvel[:6] = q0, v0
    return d, q0, v0


def held(m, commands: np.ndarray, pitch: float, speed: float) -> tuple[np.ndarray, float]:
    """Mean free-joint acceleration (forward, vertical [m/s^2], pitch [rad/s^2]) over two
    beats at the held state, and the mean positive drive power [W]."""
    d, q0, v0 = held_start(m, commands, pitch, speed)
    work = wings.state_slots(m)[0]
    f = max(commands[0, 0], 1.0)
    warm = int(round(WARM_S / m.opt.timestep))
    n = int(round(2.0 / f / m.opt.timestep))
    acc = np.zeros(6)
    for k in range(warm + n):
        if k == warm:
            w0 = d.plugin_state[work]
        mujoco.mj_step(m, d)
        if k >= warm:
            acc += d.qacc[:6]
        d.qpos[:7], d.qvel[:6] = q0, v0
    acc /= n
    # world-frame linear acceleration (the free joint's), the body-frame angular one
    return np.array([acc[0], acc[2], acc[4]]), (d.plugin_state[work] - w0) / (n * m.opt.timestep)


def search(m, speed: float, evals: int, seed: int, z0=None,
           fixed_pitch: float | None = None) -> tuple[dict, np.ndarray]:
    """CMA-ES for a trim at ``speed``: the commands and the pitch, or the commands alone at
    ``fixed_pitch`` [rad] (nose down positive)."""
    import cma

    ranges = wings.command_ranges(m)
    mass = float(m.body_subtreemass[1])

    def decode(z):
        z = np.asarray(z)
        x = 1.0 / (1.0 + np.exp(-z[:10]))
        return commands_from(x, ranges), (MAX_PITCH * np.tanh(z[10]) if fixed_pitch is None
                                          else fixed_pitch)

    def cost(z):
        c, pitch = decode(z)
        a, _ = held(m, c, pitch, speed)
        return float(a[0] ** 2 + a[1] ** 2 + (PITCH_ARM * a[2]) ** 2)

    if z0 is None:  # from the dragonfly preset's trim stroke (network.dragonfly_trim), level
        trim = cfg.load(preset="dragonfly")["network"]["dragonfly_trim"]
        x0 = np.array([trim[0] / 40, trim[1] / 0.9, 0.5, trim[3] / 1.4, trim[4] / 1.4,
                       trim[1] / 0.9, 0.5, trim[3] / 1.4, trim[4] / 1.4, 1.0 - 1e-3])
        z0 = np.log(x0 / (1 - x0))
        if fixed_pitch is None:
            z0 = np.append(z0, 0.0)
    es = cma.CMAEvolutionStrategy(z0, 0.5, {"seed": seed + 1, "maxfevals": evals,
                                            "verbose": -9})
    es.optimize(cost)
    c, pitch = decode(es.result.xbest)
    a, power = held(m, c, pitch, speed)
    return {"speed_m_s": speed, "residual_g": float(np.sqrt(es.result.fbest)) / G,
            "accel_forward_g": a[0] / G, "accel_up_g": a[1] / G,
            "pitch_accel_rad_s2": a[2], "pitch_deg": float(np.degrees(pitch)),
            "power_w_per_kg": power / mass, "evaluations": int(es.result.evaluations),
            "commands": {"frequency_hz": c[0, 0],
                         "fore": dict(zip(("amplitude", "offset", "attack_down", "attack_up"),
                                          c[0, 1:5].tolist(), strict=True)),
                         "hind": dict(zip(("amplitude", "offset", "attack_down", "attack_up"),
                                          c[2, 1:5].tolist(), strict=True)),
                         "hind_lead_rad": c[2, 5]}}, np.asarray(es.result.xbest)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--speeds", default="0,1,2,3")
    p.add_argument("--evals", type=int, default=1500)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--pitch", type=float, default=None,
                   help="hold the body at this pitch [deg, nose down +] instead of searching it")
    p.add_argument("--out")
    a = p.parse_args(argv)
    m = model()
    # a check of the probe: with the wings still (frequency 0) the held body falls at 1 g
    still, _ = held(m, np.zeros((4, 6)), 0.0, 0.0)
    out = {"free_fall_up_g": still[1] / G, "speeds": []}
    z = None
    pitch = None if a.pitch is None else float(np.radians(a.pitch))
    for v in (float(s) for s in a.speeds.split(",")):
        t0 = time.perf_counter()
        # each speed's search starts from the last one's trim (a continuation in speed) and,
        # where that is no trim, from the preset's trim stroke too; the better is kept
        tries = [search(m, v, a.evals, a.seed, z, pitch)] + (
            [search(m, v, a.evals, a.seed, fixed_pitch=pitch)] if z is not None else [])
        r, z = min(tries, key=lambda t: t[0]["residual_g"])
        r["starts"] = len(tries)
        r["wall_s"] = round(time.perf_counter() - t0, 1)
        out["speeds"].append(r)
        print(json.dumps(r), file=sys.stderr)
    text = json.dumps(out, indent=1)
    if a.out:
        from tombo.io import write_text
        write_text(a.out, text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
