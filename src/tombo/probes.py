"""Physics probes of the dragonfly that benches and reports share: its lift reserve (what it can
climb and sink), an ideal altitude hold in a vertical wind and an ideal horizontal keeper of a
point or a path in a horizontal wind (what any controller could do).

    from tombo import probes
    probes.lift_reserve()["models"]          # bench/lift_margin.py prints it
    airtime, rmse = probes.ideal_hold(probes.vertical_wind(wind, 300.0, seeds), 0.01, 1.0, np.inf)
    rms, peak = probes.ideal_track(probes.horizontal_wind(wind, 300.0, seeds, 0.01), 0.01, 3.0)

Each is a measurement or a closed-form model, not a result: the reproduction's section 7
(``tombo_experiments.beyond``) runs them beside its trained controllers.
"""

from __future__ import annotations

import dataclasses
import itertools

import mujoco
import numpy as np

from tombo import config as cfg
from tombo import sim, wings
from tombo.model import WINGS, ModelConfig, build_model, build_spec
from tombo.wind import Wind, WindConfig

PAPER_WING_THICKNESS = ModelConfig.wing_thickness  # [m] the default: the paper presets' wings


def _vertical_model(wing_thickness: float, armature: float = 0.0):
    """The dragonfly on a vertical slider (no rotation, no tilt) from 100 m; ``armature`` adds
    inertia to the slide only (a large one holds the body still against the strokes)."""
    spec = build_spec(ModelConfig(start_altitude=100.0, wing_thickness=wing_thickness))
    spec.delete(spec.joint("root"))
    slide = spec.body("thorax").add_joint()
    slide.name, slide.type, slide.axis = "lift", mujoco.mjtJoint.mjJNT_SLIDE, [0.0, 0.0, 1.0]
    slide.armature = armature
    for key in list(spec.keys):
        spec.delete(key)
    return spec.compile()


def _stroke(model, command, seconds: float, sample_dt: float = 0.01):
    """Constant (f, A, tau) on every wing: the slide's position and velocity every
    ``sample_dt`` s."""
    data = mujoco.MjData(model)
    ids = wings.actuator_ids(model)
    for k, value in enumerate(command):
        data.ctrl[ids[:, k]] = value
    every = int(round(sample_dt / model.opt.timestep))
    z, v = [], []
    for _ in range(int(round(seconds / sample_dt))):
        mujoco.mj_step(model, data, nstep=every)
        z.append(float(data.qpos[0]))
        v.append(float(data.qvel[0]))
    return np.array(z), np.array(v)


def lift_reserve(thicknesses: tuple[float, ...] | None = None) -> dict:
    """What the dragonfly can climb and sink, per wing thickness (``bench/lift_margin.py``
    prints it; section 7 of the reproduction quotes it; default: the paper presets' 2 mm wings
    and the robust preset's).

    On a vertical slider (so that no tilt mixes in), from 100 m in still air, constant commands
    on every wing: the climb (mean vertical speed between 0.5 and 1 s) at the top of the strokes
    (40 Hz, 1.2 rad) for several twists, and the same strokes' mean force with the body held
    (a slide of 10 kg inertia: nothing recoils), as a multiple of the weight; the standard
    deviation of the vertical velocity sampled at the control rate (100 Hz) at the preset's
    trim: how much each stroke shakes the body; in free flight, the sink without strokes."""
    robust = cfg.load(preset="robust")
    if thicknesses is None:
        thicknesses = (PAPER_WING_THICKNESS, robust["model"]["wing_thickness"])
    trim = tuple(robust["network"]["trim"])
    out = []
    for thickness in thicknesses:
        free = build_model(start_altitude=100.0, wing_thickness=thickness)
        top = float(wings.command_ranges(free)[0, 0, 1])
        mass = float(free.body_subtreemass[free.body("thorax").id])
        wing_mass = sum(float(free.body_mass[free.body(w).id]) for w in WINGS)
        model = _vertical_model(thickness)
        climbs = []
        for twist in (1.0, 1.2, 1.4):
            z, _ = _stroke(model, (top, 1.2, twist), 1.0)
            climbs.append({"twist": twist, "climb_m_s": float((z[99] - z[49]) / 0.5)})
        held = _vertical_model(thickness, armature=10.0)
        _, v = _stroke(held, (top, 1.2, 1.4), 0.5, sample_dt=1.0 / top)  # whole strokes
        k = len(v) // 2  # the mean acceleration over the second half: v[i] is at (i + 1) / top
        accel = (v[-1] - v[k]) / ((len(v) - 1 - k) / top)
        held_lift = float(((mass + 10.0) * accel + mass * 9.8) / (mass * 9.8))
        z, v = _stroke(model, trim, 1.0)
        r = sim.evaluate(wings.constant(free, 0.0, 0.0, 0.0), 4.0, model=free, population=1)
        upright = _upright_climb(free, top)
        out.append({
            "wing_thickness_m": thickness, "mass_g": 1e3 * mass,
            "wing_share": wing_mass / mass, "frequency": top, "climb": climbs,
            "held_lift_weights": held_lift, "trim": list(trim),
            "trim_climb_m_s": float((z[99] - z[49]) / 0.5),
            "trim_shake_m_s": float(np.std(v[50:])),
            "sink_m_s": float(-(r.altitude[0, 399] - r.altitude[0, 299])),
            "upright_climb": upright})
    return {"models": out}


UPRIGHT_TWISTS = (0.8, 1.0, 1.2, 1.4, 1.5)  # [rad] of the fore and the hind pair
UPRIGHT_AMPLITUDES = (1.0, 1.2)  # [rad]
UPRIGHT_MIN_UP = 0.9  # body up . world up at every control step: upright (< 26 degrees)


def _upright_climb(model, frequency: float) -> dict:
    """The best climb of constant strokes in free flight that stays upright: the fore and the
    hind pair each at ``frequency`` with their own amplitude and twist (a grid of
    ``UPRIGHT_AMPLITUDES`` x ``UPRIGHT_TWISTS`` per pair), from rest, with no controller; the
    climb is the mean vertical speed between 0.5 and 1 s of the combinations whose body stays
    upright (``UPRIGHT_MIN_UP``) throughout the second. Differential strokes balance the
    pitch that equal ones give at full power (equal ones tumble at twist 1.4)."""
    grid = list(itertools.product(UPRIGHT_AMPLITUDES, UPRIGHT_TWISTS, UPRIGHT_AMPLITUDES,
                                  UPRIGHT_TWISTS))
    command = np.zeros((len(grid), 4, 3))
    for i, (af, tf, ah, th) in enumerate(grid):
        command[i, :2] = frequency, af, tf  # fore_left, fore_right
        command[i, 2:] = frequency, ah, th  # hind_left, hind_right
    r = sim.evaluate(lambda obs: command, 1.0, model=model, population=len(grid))
    climb = (r.altitude[:, 99] - r.altitude[:, 49]) / 0.5
    ok = (r.up_dot[:, :100] >= UPRIGHT_MIN_UP).all(axis=1) & ~r.touched
    i = int(np.argmax(np.where(ok, climb, -np.inf)))
    af, tf, ah, th = grid[i]
    return {"climb_m_s": float(climb[i]), "fore": [af, tf], "hind": [ah, th],
            "upright_share": float(ok.mean())}


def ideal_hold(w: np.ndarray, dt: float, climb: float, sink: float,
               target: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """An idealised altitude hold in the vertical wind ``w`` (T, n) [m/s] sampled every ``dt``
    s: a flyer that sees the wind, answers at once, and climbs or sinks through the air at any
    rate in [-``sink``, ``climb``], always straight towards ``target`` (c = clip(-w - e / dt),
    e the altitude error: it cancels the wind and the error within one step where it can).
    Its altitude z' = w + c starts at ``target``; it lands when z reaches 0. Returns each
    flight's airtime [s] and altitude RMS error over it [m]. It is below 10 m only while a
    downdraft outruns the climb, and then as little as any flyer with that climb can be that
    holds 10 m meanwhile (a controller could bank altitude above 10 m beforehand, at a cost in
    precision)."""
    w = np.asarray(w, dtype=np.float64)
    steps, n = w.shape
    z = np.full(n, float(target))
    up = np.ones(n, dtype=bool)
    sq = np.zeros(n)
    airtime = np.full(n, steps * dt)
    for k in range(steps):
        c = np.clip(-w[k] - (z - target) / dt, -sink, climb)
        z = np.where(up, z + (w[k] + c) * dt, z)
        landed = up & (z <= 0.0)
        airtime[landed] = (k + 1) * dt
        up &= ~landed
        sq += np.where(up | landed, (z - target) ** 2, 0.0)
    return airtime, np.sqrt(sq / np.round(airtime / dt))


def ideal_track(w: np.ndarray, dt: float, airspeed: float, target=None,
                reference=None) -> tuple[np.ndarray, np.ndarray]:
    """An idealised horizontal keeper in the horizontal wind ``w`` (T, n, 2) [m/s], each value
    held over a step of ``dt`` s: a flyer that sees the wind, answers at once and flies through
    the air at any horizontal velocity of magnitude up to ``airspeed`` [m/s], always straight
    towards the target's next position (a = clip_|.|(g - w, airspeed) with the ground velocity
    g = (target(t + dt) - x) / dt: it cancels the wind and the error within one step where it
    can). ``target`` (T + 1, 2) [m]: the target at the step ends (default: the origin; the
    flyer starts on it). ``reference`` (T + 1, 2) [m]: where the distances are measured from
    (default: the target; another one measures a keeper aimed off the point, e.g. upwind).
    Returns each flight's RMS distance to the reference at the step ends [m] and its largest.
    It is off the target only while the wind, or the wind and the target's motion together,
    outrun ``airspeed``, and then as little as any flyer with that airspeed can be that holds
    the target meanwhile (no acceleration limit, no lag; a controller could stand off upwind
    beforehand, at a cost in precision, as ``ideal_hold``'s could bank altitude)."""
    w = np.asarray(w, dtype=np.float64)
    steps, n, _ = w.shape
    p = np.zeros((steps + 1, 2)) if target is None else np.asarray(target, dtype=np.float64)
    if p.shape != (steps + 1, 2):
        raise ValueError(f"target must be ({steps + 1}, 2), got {p.shape}")
    ref = p if reference is None else np.asarray(reference, dtype=np.float64)
    if ref.shape != (steps + 1, 2):
        raise ValueError(f"reference must be ({steps + 1}, 2), got {ref.shape}")
    x = np.tile(p[0], (n, 1))
    sq, peak = np.zeros(n), np.zeros(n)
    for k in range(steps):
        a = (p[k + 1] - x) / dt - w[k]
        norm = np.linalg.norm(a, axis=1, keepdims=True)
        a *= np.minimum(1.0, airspeed / np.maximum(norm, 1e-300))
        x = x + (w[k] + a) * dt
        d = np.linalg.norm(x - ref[k + 1], axis=1)
        sq += d * d
        peak = np.maximum(peak, d)
    return np.sqrt(sq / steps), peak


def horizontal_wind(wind: WindConfig, seconds: float, seeds, dt: float) -> np.ndarray:
    """The horizontal wind (T, n, 2) [m/s] of ``wind`` for simulation seeds ``seeds`` (those
    of a flight with ``seed=S``: ``sim.individual_seeds(S, 1)``), held over control steps of
    ``dt`` s (the series a flight with that control step meets) for ``seconds``."""
    field = Wind(wind, np.asarray(seeds, dtype=np.uint64), dt)
    return np.array([field.next()[:, :2] for _ in range(int(round(seconds / dt)))])


def vertical_wind(wind: WindConfig, seconds: float, seeds, dt: float = 0.01,
                  turbulence: str | None = None) -> np.ndarray:
    """The vertical wind (T, n) [m/s] of ``wind`` (or of it with another Dryden level,
    ``turbulence``) for simulation seeds ``seeds`` (those of ``tombo eval --seed S``:
    ``sim.individual_seeds(S, 1)``), sampled every ``dt`` s for ``seconds``."""
    if turbulence is not None:
        wind = dataclasses.replace(wind, turbulence=turbulence)
    field = Wind(wind, np.asarray(seeds, dtype=np.uint64), dt)
    return np.array([field.next()[:, 2] for _ in range(int(round(seconds / dt)))])
