"""The report's section "The dragonfly preset" (issue 18): the anax flyer trained to hover in
real wind, tested, its wing motion beside the published kinematics, and an ablation.

    tombo reproduce --only dragonfly --out repro           # this section alone
    tombo reproduce --only dragonfly --out repro --quick   # tiny budgets (a smoke test)

Trains the ``dragonfly`` preset with each of ``SEEDS`` (5 training seeds), timing each training
(wall and CPU seconds, and the machine's load average, as the machine is shared), and tests
every kept controller in three conditions, ``TEST_SECONDS`` each in random drag, with test seeds
training never used (``TEST_SEED`` + condition offset + training seed; ``tombo eval --seed``):

- still air;
- wind: ``TEST_WIND`` m/s towards world -x (180 degrees: outside the training directions,
  -135..135), with its own turbulence (``turbulence = "wind"``), and a 1 - cosine gust of
  ``TEST_GUST`` m/s across it at ``TEST_GUST_AT`` s;
- the old wind test of section 7: ``OLD_WIND`` m/s with moderate Dryden turbulence and the same
  gust.

Per flight: ``tombo eval --json``'s figures (airtime, altitude RMS, upside-down share, commands
at a limit, drive power per body mass), the tilt (angle of body up from world up: mean and 95th
percentile), the rate of turn about the vertical (mean |r|: circling) and the commands' RMS
change per control step. The five seeds' flights of one condition fly in one batch (each its own
seed): the same flights ``tombo eval`` flies one by one.

The wing motion: the seed-0 controller in still air for ``BEAT_SECONDS`` after ``BEAT_AFTER`` s,
every physics step recorded; from the hinge angles the beat frequency, each wing's flap
amplitude, the hind wings' phase lead over the fore wings (first harmonics) and the pitch at
mid-downstroke and mid-upstroke (the geometric angle of attack to the stroke plane), beside the
published kinematics (``PUBLISHED``).

The ablation: the preset with one fitness term, or its extended observations, removed at a time
(``ABLATION``), trained with training seed 0 only for ``ABLATION_GENERATIONS`` (CPU: one seed
per arm; the section says so), beside the preset's own seed-0 checkpoint after as many
generations, tested for ``ABLATION_TEST_SECONDS`` in still air and the wind test.
"""

from __future__ import annotations

import dataclasses
import json
import os
import resource
import time
from pathlib import Path

import numpy as np

from tombo import config as cfg
from tombo import runs, sim, wings
from tombo.controllers.ann import MLP
from tombo.io import write_text
from tombo.model import build_model_and_xml
from tombo.tasks.hover import flight_metrics
from tombo.testflight import CommandLimits, attitude_and_command_metrics, power_metrics
from tombo.trajectory import Trajectory
from tombo.wind import Gust, WindConfig

SEEDS = (0, 1, 2, 3, 4)
TEST_SECONDS, QUICK_TEST_SECONDS = 300.0, 0.5
TEST_WIND = 3.0  # [m/s] towards world -x
OLD_WIND = 2.0  # [m/s] section 7's wind test
TEST_GUST = 3.0  # [m/s] across the wind (world +y)
TEST_GUST_AT, TEST_GUST_SECONDS = 150.0, 2.0  # [s] as section 7's
TEST_SEED = 4000  # + 100 x condition + training seed: seeds no training used
TARGET_STILL_RMSE_M, TARGET_WIND_RMSE_M = 0.2, 0.3
TARGET_WIND_SEEDS = 4  # of 5
TARGET_TRAIN_S = 15 * 60.0
SUN_LAN_W_PER_KG = 37.0  # Sun & Lan 2004: a hovering dragonfly's mechanical power per body mass
FRAME_DT = 0.02  # [s] the test trajectories' frame interval
BEAT_AFTER, BEAT_SECONDS = 2.0, 0.2  # [s] the wing-motion recording (about 5 beats at 26 Hz)
TIMING = "dragonfly_timing.json"  # in each run directory: how long its training took
# published dragonfly hover kinematics (REFERENCE.md)
PUBLISHED = (
    ("Sun & Lan 2004 (Aeschna juncea, Norberg's kinematics)",
     {"stroke_plane_deg": 52.0, "attack_down_deg": 52.0, "attack_up_deg": 8.0,
      "hind_lead_deg": 180.0}),
    ("Wang & Russell 2007 (Libellula pulchella, tethered)",
     {"stroke_plane_deg": 53.0, "flap_amplitude_deg": 40.0, "hind_flap_amplitude_deg": 45.0,
      "hind_lead_deg": 22.0, "frequency_hz": 33.4}),
    ("Azuma et al. 1985 (Sympetrum frequens, climbing)",
     {"stroke_plane_deg": 37.0, "flap_amplitude_deg": 43.0, "hind_flap_amplitude_deg": 47.0,
      "hind_lead_deg": 77.0, "frequency_hz": 41.5}),
    ("Azuma & Watanabe 1988 (Anax parthenope julius)", {"frequency_hz": 26.5}),
)
# the ablation: the preset with one term (or the extended observations) removed at a time
# (training seed 0), each trained for ABLATION_GENERATIONS, against the preset's own seed-0
# controller after as many generations (the upright gate, which the preset also sets, was
# ablated for the seed's flyer in section 7)
ABLATION = {
    "no command-rate cost": {"task.w_command_rate": 0.0},
    "no turn cost": {"task.w_turn": 0.0},
    "no wide altitude term": {"task.w_wide": 0.0},
    # the seed's 9 observations instead of the airspeed set's 16 (issue 18: "the extended
    # observations where they help"); they have no velocities to filter
    "no extended observations": {"network.observations": "seed", "network.velocity_filter": 0.0},
}
ABLATION_GENERATIONS = 100
ABLATION_IN_FULL_RUN = True  # False: the full run skips the arms (--quick always runs one)
ABLATION_TEST_SECONDS = 60.0  # [s] the ablation's tests (CPU: shorter than the preset's)


def test_winds(seconds: float) -> dict[str, WindConfig]:
    gust = (Gust((0.0, TEST_GUST, 0.0), min(TEST_GUST_AT, seconds / 2), TEST_GUST_SECONDS),)
    return {
        "still air": WindConfig(),
        "wind 3 m/s, its own turbulence": WindConfig(steady=(-TEST_WIND, 0.0, 0.0),
                                                     turbulence="wind", gusts=gust),
        "old wind test (2 m/s, moderate)": WindConfig(steady=(-OLD_WIND, 0.0, 0.0),
                                                      turbulence="moderate", gusts=gust),
    }


@dataclasses.dataclass
class Flight:
    """One test flight's figures (``tombo eval --json``'s and the tilt, turn and command rate)."""

    seed: int  # the training seed
    test_seed: int  # tombo eval --seed
    airtime_s: float
    altitude_rmse_m: float
    upside_down_fraction: float
    command_limit_fraction: float
    command_rate_rms: float  # RMS change of the commands per control step [range fractions]
    tilt_mean_deg: float
    tilt_p95_deg: float
    turn_rate_mean: float  # mean |rate of turn about world up| [rad/s]
    drift_rms_m: float
    power_w_per_kg_mean: float
    power_w_per_kg_peak: float
    trajectory: str
    # mean |net change of heading| over 1 s windows of the airborne flight [rad/s]: circling,
    # without the body's yaw wobble at the wing beat (which turn_rate_mean counts)
    heading_rate: float = float("nan")


def headings(body_quat: np.ndarray) -> np.ndarray:
    """The body's heading [rad], its x axis on the ground, unwrapped, from (N, 4) w-x-y-z
    quaternions."""
    w, x, y, z = np.asarray(body_quat, dtype=np.float64).T
    return np.unwrap(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))


def turn_rate(time: np.ndarray, heading: np.ndarray, window: float = 1.0) -> float:
    """Mean |heading change| per ``window`` s over whole windows [rad/s] of an unwrapped
    ``heading`` (N,) at the uniform ``time`` (N,); NaN for less than a window."""
    step = int(round(window / np.median(np.diff(time))))
    if step < 1 or len(heading) <= step:
        return float("nan")
    return float(np.mean(np.abs(np.diff(heading[::step]))) / window)


def heading_rate(trajectory: str | Trajectory, airtime: float, window: float = 1.0) -> float:
    """``turn_rate`` of the airborne frames (the heading: ``headings``); ``trajectory`` a
    Trajectory or the file of one."""
    traj = trajectory if isinstance(trajectory, Trajectory) else Trajectory.load(trajectory)
    keep = traj.time <= airtime + 1e-9
    return turn_rate(traj.time, headings(traj.body_quat[keep, 0]), window)


@dataclasses.dataclass
class Trained:
    seed: int
    run: str
    generations: int
    wall_s: float  # the training's wall time
    cpu_s: float | None  # its CPU time (user + system, every thread); None: not timed here
    load: list[float] | None  # the 1-minute load average at its start and end
    best_fitness: float
    cores: int | None = None  # the training machine's core count; None: not recorded


def train_timed(rep, name: str, config: dict) -> Trained:
    """rep.trained, with the CPU time and load of a training this call ran (kept in the run
    directory, so that a rerun that reuses the run reports them too)."""
    run = rep.out / "runs" / name
    before = resource.getrusage(resource.RUSAGE_SELF)
    load0, t0 = os.getloadavg()[0], time.perf_counter()
    was_done = (run / "metrics.csv").exists() and \
        len(runs.read_metrics(run)["generation"]) >= config["generations"]
    rep.trained(name, config)
    if not was_done:
        after = resource.getrusage(resource.RUSAGE_SELF)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        write_text(run / TIMING, json.dumps({"cpu_s": cpu, "load": [load0, os.getloadavg()[0]],
                                             "wall_s": time.perf_counter() - t0,
                                             "cores": os.cpu_count()}))
    timing = json.loads((run / TIMING).read_text()) if (run / TIMING).exists() else {}
    m = runs.read_metrics(run)
    controller = runs.load_controller(run / "best.npz")
    return Trained(config["seed"], str(run), int(m["generation"][-1]),
                   float(m["wall_s"][-1]), timing.get("cpu_s"), timing.get("load"),
                   float(controller["fitness"]), timing.get("cores"))


def fly(controllers: list[Path], seeds: list[int], test_seeds: list[int], seconds: float,
        wind: WindConfig, out: Path, threads=None) -> list[Flight]:
    """Each controller's test flight (its own test seed), those not flown yet in one batch
    (``tombo eval``'s flights, flown together: each the flight it is alone), trajectories and
    figures written under ``out``; a flight already there (the same controller, test seed,
    length and wind) is read back instead of flown again."""
    keys = [{"controller": runs.load_controller(c)["checksum"], "test_seed": t,
             "seconds": seconds, "wind": dataclasses.asdict(wind)}
            for c, t in zip(controllers, test_seeds, strict=True)]
    stored = [out / f"seed{s}.json" for s in seeds]
    todo = [i for i, (k, path) in enumerate(zip(keys, stored, strict=True))
            if not path.exists() or json.loads(path.read_text()).get("key") != json.loads(
                json.dumps(k))]
    if todo:
        flown = _fly([controllers[i] for i in todo], [seeds[i] for i in todo],
                     [test_seeds[i] for i in todo], seconds, wind, out, threads)
        for i, f in zip(todo, flown, strict=True):
            write_text(stored[i], json.dumps({"key": keys[i], "flight": dataclasses.asdict(f)}))
    flights = [Flight(**json.loads(path.read_text())["flight"]) for path in stored]
    return [dataclasses.replace(f, heading_rate=heading_rate(f.trajectory, f.airtime_s))
            for f in flights]


def _fly(controllers, seeds, test_seeds, seconds, wind, out, threads) -> list[Flight]:
    loaded = [runs.load_controller(c) for c in controllers]
    config = cfg.loads(loaded[0]["config_toml"])
    config["air"]["mode"] = "random"
    model, xml = build_model_and_xml(cfg.model_config(config))
    spec = cfg.network_spec(config)
    ranges = wings.command_ranges(model)
    net = MLP.from_genomes(np.stack([c["genome"] for c in loaded]), spec, ranges)
    counted = CommandLimits(net, ranges)
    ev = sim.Evaluator(model, len(loaded), threads=threads,
                       control_dt=config["episode"]["control_dt"], model_xml=xml)
    target = cfg.task(config).target
    individual = np.concatenate([sim.individual_seeds(s, 1) for s in test_seeds])
    r = ev.run(counted, seconds, seeds=individual, wind=wind, stop_on_touch=True, target=target,
               record=range(len(loaded)), frame_dt=FRAME_DT)
    m = {**flight_metrics(r, target[2], target[:2]), **power_metrics(r),
         **attitude_and_command_metrics(r, counted.shares)}
    airborne = (r.time[None, :] <= r.airtime[:, None] + 1e-9) & np.isfinite(r.altitude)
    flights = []
    for i, (seed, test_seed) in enumerate(zip(seeds, test_seeds, strict=True)):
        a = airborne[i]
        c = r.commands[i].reshape(len(r.time), -1)
        rate = np.sqrt(np.mean(np.diff(c[a], axis=0) ** 2)) if a.sum() > 1 else float("nan")
        path = out / f"seed{seed}.npz"
        r.trajectories[i].save(path)
        flights.append(Flight(
            seed, test_seed, float(r.airtime[i]), float(m["altitude_rmse_m"][i]),
            float(m["upside_down_fraction"][i]), float(m["command_limit_fraction"][i]),
            float(rate), float(m["tilt_mean_deg"][i]), float(m["tilt_p95_deg"][i]),
            float(np.mean(np.abs(r.yaw_rate[i][a]))) if a.any() else float("nan"),
            float(m["drift_rms_m"][i]), float(m["power_w_per_kg_mean"][i]),
            float(m["power_w_per_kg_peak"][i]), str(path)))
    return flights


def wing_motion(controller: Path, seconds: float, after: float, threads=None) -> dict:
    """The controller in still air (uniform drag), every physics step recorded from ``after``
    s for ``seconds`` s: the hinge angles and what they say (module docstring)."""
    c = runs.load_controller(controller)
    config = cfg.loads(c["config_toml"])
    model, xml = build_model_and_xml(cfg.model_config(config))
    spec = cfg.network_spec(config)
    net = MLP.from_genomes(c["genome"][None], spec, wings.command_ranges(model))
    ev = sim.Evaluator(model, 1, threads=threads, control_dt=config["episode"]["control_dt"],
                       model_xml=xml)
    r = ev.run(net, after + seconds, seed=TEST_SEED, record=[0], frame_dt=model.opt.timestep,
               stop_on_touch=True, target=cfg.task(config).target)
    traj = r.trajectories[0]
    keep = traj.time >= after - 1e-12
    t = traj.time[keep] - after
    angles = {}
    for w in wings.WINGS:
        for hinge in ("flap", "twist"):
            adr = model.joint(f"{w}_{hinge}").qposadr[0]
            angles[f"{w}_{hinge}"] = traj.qpos[keep, adr]
    out = {"time": t.tolist(), "airborne": bool(r.airtime[0] >= after + seconds - 1e-9),
           "after_s": after, "seconds": seconds,
           "stroke_plane_deg": float(config["model"]["stroke_plane"])
           if config["model"]["stroke_plane"] >= 0 else 52.0,
           "angles": {k: v.tolist() for k, v in angles.items()}}
    out.update(kinematics(t, angles, model.opt.timestep))
    return out


def kinematics(t: np.ndarray, angles: dict[str, np.ndarray], dt: float) -> dict:
    """Beat frequency (upward zero crossings of the fore-left flap about its mean), flap
    amplitudes (first harmonic), the hind wings' lead (first harmonics' phase difference) and
    the pitch at mid-down- and mid-upstroke (the flap's fastest fall and rise) as angles of
    attack to the stroke plane (downstroke: the pitch; upstroke: 180 deg less the pitch)."""
    fl = angles["fore_left_flap"] - np.mean(angles["fore_left_flap"])
    ups = np.flatnonzero((fl[:-1] < 0) & (fl[1:] >= 0))
    if len(ups) < 2:
        return {"frequency_hz": float("nan")}
    period = float(np.mean(np.diff(t[ups])))
    f = 1.0 / period
    span = slice(ups[0], ups[-1])  # whole beats
    tt = t[span]
    basis = np.exp(-2j * np.pi * f * tt)

    def harmonic(x):
        return 2 * np.mean((x[span] - np.mean(x[span])) * basis)

    h = {w: harmonic(angles[f"{w}_flap"]) for w in wings.WINGS}
    lead = np.degrees(np.angle(h["hind_left"] / h["fore_left"]))
    lead_r = np.degrees(np.angle(h["hind_right"] / h["fore_right"]))
    attacks = {}
    for w in ("fore_left", "hind_left"):
        v = np.gradient(angles[f"{w}_flap"], dt)
        pitch = np.degrees(angles[f"{w}_twist"])
        # positive flap raises the wing: the downstroke falls (v < 0)
        down = v[span] < -0.8 * np.max(-v[span])
        up = v[span] > 0.8 * np.max(v[span])
        attacks[w] = (float(np.mean(pitch[span][down])), float(180.0 - np.mean(pitch[span][up])))
    return {"frequency_hz": f,
            "flap_amplitude_deg": {w: float(np.degrees(abs(h[w]))) for w in wings.WINGS},
            "hind_lead_deg": float(lead), "hind_lead_right_deg": float(lead_r),
            "attack_down_deg": {w: a[0] for w, a in attacks.items()},
            "attack_up_deg": {w: a[1] for w, a in attacks.items()}}


def slug(name: str) -> str:
    """An ablation arm's run label."""
    return "dragonfly-ablation-" + "".join(c if c.isalnum() else "-"
                                           for c in name.split(" (")[0]).lower()


def plan(rep, quick: bool) -> list[tuple[str, dict]]:
    """Every training of the section, in order: (run label, config)."""
    seeds = rep.seeds[:1] if quick else SEEDS
    quick_budget = {"generations": 1, "population": 4, "episode.seconds": 0.2,
                    "episode.validation_seconds": 0.2, "episode.validation_flights": 1,
                    "episode.evaluations": 1} if quick else {}
    runs_ = [(f"dragonfly-seed{s}", rep.beyond_config("dragonfly", s, quick_budget))
             for s in seeds]
    arms = list(ABLATION.items())[:1] if quick else \
        (ABLATION.items() if ABLATION_IN_FULL_RUN else [])
    gens = 1 if quick else ABLATION_GENERATIONS
    runs_ += [(f"{slug(name)}-seed{seeds[0]}",
               rep.beyond_config("dragonfly", seeds[0],
                                 {**quick_budget, **overrides, "generations": gens}))
              for name, overrides in arms]
    return runs_


def run(rep, quick: bool) -> dict:
    """Train, test, record the wing motion, ablate (``rep``: the Reproduction)."""
    seconds = QUICK_TEST_SECONDS if quick else TEST_SECONDS
    winds = test_winds(seconds)
    trainings = dict(plan(rep, quick))
    trained = {}
    for label, config in trainings.items():
        rep.log(f"  {label}")
        trained[label] = train_timed(rep, label, config)

    def tested(label: str, runs_: list[Trained], controllers: list[Path], conditions,
               seconds: float = seconds) -> dict:
        winds = test_winds(seconds)
        tests = {}
        seeds = [t.seed for t in runs_]
        for k, name in enumerate(conditions):
            out = rep.out / "flights" / f"{label}-{k}"
            out.mkdir(parents=True, exist_ok=True)
            rep.log(f"  {label}: {name}, {len(seeds)} flight(s) of {seconds:g} s")
            tests[name] = fly(controllers, seeds, [TEST_SEED + 100 * k + s for s in seeds],
                              seconds, winds[name], out, rep.threads)
        return {"trained": runs_, "tests": tests,
                "metrics": [runs.read_metrics(Path(t.run)) for t in runs_]}

    main = [t for label, t in trained.items() if not label.startswith("dragonfly-ablation")]
    results = {"seconds": seconds, "quick": quick,
               "winds": {k: dataclasses.asdict(w) for k, w in winds.items()},
               "preset": cfg.load(preset="dragonfly")}
    results["main"] = tested("dragonfly", main, [Path(t.run) / "best.npz" for t in main],
                             list(winds))
    first = Path(main[0].run)
    results["wing"] = wing_motion(first / "best.npz", 0.06 if quick else BEAT_SECONDS,
                                  0.1 if quick else BEAT_AFTER, rep.threads)
    results["ablation"] = {}
    if not (quick or ABLATION_IN_FULL_RUN):
        return results
    two = list(winds)[:2]
    gens = 1 if quick else ABLATION_GENERATIONS
    at = min(gens, main[0].generations)
    base = dataclasses.replace(main[0], generations=at)
    results["ablation_generations"] = at
    short = QUICK_TEST_SECONDS if quick else ABLATION_TEST_SECONDS
    results["ablation_seconds"] = short
    results["ablation_base"] = tested(f"dragonfly-ablation-base-g{at}", [base],
                                      [rep.controller_at(first, at)], two, short)
    for name in (list(ABLATION)[:1] if quick else ABLATION):
        t = trained[f"{slug(name)}-seed{main[0].seed}"]
        results["ablation"][name] = tested(slug(name), [t], [Path(t.run) / "best.npz"], two,
                                           short)
    return results


def summary(r: dict) -> dict:
    """results.json's part: every number of the section (no arrays of the wing motion)."""
    def arm(a: dict) -> dict:
        return {"trained": [dataclasses.asdict(t) for t in a["trained"]],
                "tests": {k: [dataclasses.asdict(f) for f in v] for k, v in a["tests"].items()}}

    wing = {k: v for k, v in r["wing"].items() if k not in ("time", "angles")}
    out = {"seconds": r["seconds"], "winds": r["winds"], "main": arm(r["main"]), "wing": wing,
           "ablation": {k: arm(v) for k, v in r["ablation"].items()}}
    if r["ablation"]:
        out.update(ablation_generations=r["ablation_generations"],
                   ablation_seconds=r["ablation_seconds"], ablation_base=arm(r["ablation_base"]))
    return out


def figures(r: dict, fig: Path) -> dict[str, Path]:
    """The fitness curves, each condition's flight paths and the wing motion."""
    from tombo import figures as figs

    made = {"dragonfly_fitness": figs.fitness_curves(
        {"dragonfly": r["main"]["metrics"]}, fig / "dragonfly_fitness.png",
        "Fitness transition: the dragonfly preset (5 seeds)")}
    for k, (name, flights) in enumerate(r["main"]["tests"].items()):
        made[f"dragonfly_paths_{k}"] = paths_figure(flights, fig / f"dragonfly_paths_{k}.png",
                                                    name, r["seconds"])
    made["dragonfly_wing"] = wing_figure(r["wing"], fig / "dragonfly_wing.png")
    return made


def paths_figure(flights: list[Flight], out: Path, title: str, seconds: float) -> Path:
    """Every seed's flight: the horizontal path from above and the altitude against time."""
    from tombo.figures import _pyplot, _save

    plt = _pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    for f in flights:
        traj = Trajectory.load(f.trajectory)
        keep = traj.time <= f.airtime_s + 1e-9
        pos = traj.body_pos[keep, 0]
        label = f"seed {f.seed}: {f.airtime_s:.0f} s, RMS {f.altitude_rmse_m:.2f} m"
        ax.plot(pos[:, 0], pos[:, 1], lw=1.0, label=label)
        ax.scatter(pos[-1, 0], pos[-1, 1], marker="x", color="k", s=20)
        ax2.plot(traj.time[keep], pos[:, 2], lw=0.9)
    ax.scatter([0.0], [0.0], color="#e0b000", edgecolor="k", s=50, zorder=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}: paths from above", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax2.axhline(10.0, color="#e0b000", ls="--", lw=1.2, label="target")
    ax2.set_xlim(0, seconds)
    ax2.set_ylim(bottom=0)
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("altitude [m]")
    ax2.set_title("altitude", fontsize=10)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    return _save(fig, out)


def wing_figure(w: dict, out: Path) -> Path:
    """Flap and pitch of the left fore and hind wings over a few beats, with the published
    angles of attack (Sun & Lan 2004) and flap amplitudes (Wang & Russell 2007) marked."""
    from tombo.figures import _pyplot, _save

    plt = _pyplot()
    t = 1000 * np.asarray(w["time"])
    a = {k: np.degrees(np.asarray(v)) for k, v in w["angles"].items()}
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for wing, colour in (("fore_left", "#3b6ea5"), ("hind_left", "#c0504d")):
        name = wing.replace("_", " ")
        ax.plot(t, a[f"{wing}_flap"], color=colour, lw=1.4, label=f"{name} flap")
        ax2.plot(t, a[f"{wing}_twist"], color=colour, lw=1.4, label=f"{name} pitch")
    for amp in (40.0, -40.0):
        ax.axhline(amp, color="grey", ls=":", lw=1,
                   label="+-40 deg (Wang & Russell 2007, forewing)" if amp > 0 else None)
    ax.set_ylabel("flap [deg]")
    ax.set_title(f"Wing motion, seed 0 in still air (stroke plane {w['stroke_plane_deg']:g} deg "
                 f"to the body axis; measured lead of the hind wings "
                 f"{w.get('hind_lead_deg', float('nan')):.0f} deg)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax2.axhline(52.0, color="grey", ls="--", lw=1, label="52 deg: downstroke attack (Sun & Lan)")
    ax2.axhline(180.0 - 8.0, color="grey", ls=":", lw=1,
                label="180 - 8 deg: upstroke attack 8 deg (Sun & Lan)")
    ax2.set_ylabel("pitch [deg]")
    ax2.set_xlabel("time [ms]")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7, loc="upper right")
    return _save(fig, out)
