"""Section 9 of REPORT.md, "The dragonfly preset": its Markdown, from templates over the measured
results (``tombo_experiments.dragonfly.run``). What the preset is and why: docs/dragonfly.md;
this module writes only what a run measured."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from tombo import observations
from tombo_experiments.dragonfly import ABLATION as ABLATION_ARMS
from tombo_experiments.dragonfly import (
    ABLATION_GENERATIONS,
    PUBLISHED,
    SUN_LAN_W_PER_KG,
    TARGET_STILL_RMSE_M,
    TARGET_TRAIN_S,
    TARGET_WIND_RMSE_M,
    TARGET_WIND_SEEDS,
    TEST_SEED,
    Flight,
)
from tombo_experiments.markdown import rel

TITLE = "The dragonfly preset"
INTRO = ("`tombo train --preset dragonfly`: the anax flyer (section 8) trained by CMA-ES "
         "(population {population}, {generations} generations of {episode:g} s, {evaluations} "
         "flights per individual and generation) under variation: random starts, steady winds "
         "of {wlo:g}-{whi:g} m/s towards {dlo:g}..{dhi:g} deg, each with its own turbulence "
         "(`turbulence = \"{turbulence}\"`), random gusts up to {gust:g} m/s, still air for the "
         "first {wind_from} generations, the wind ramped in over {ramp}; observations "
         "`{observations}` ({inputs}), a zero network flying the trim stroke {trim}. The "
         "fitness: Eq. 2 with a {tol:g} m tolerance, the wide altitude "
         "term (w_wide {w_wide:g}, {wide_tol:g} m), gated by uprightness (`upright_gate` "
         "{gate}), and the natural-flight costs of `tombo.tasks.base`: the commands' rate of "
         "change (`w_command_rate` {w_rate:g}) and turning about the vertical (`w_turn` "
         "{w_turn:g} at `turn_scale` {scale:g} rad/s). The kept controller is CMA-ES's mean "
         "validated on fixed flights (`keep = \"validated\"`). Every number below is measured "
         "by this run; the tests fly {seconds:g} s in random drag with test seeds training "
         "never used (`tombo eval --seed {test_seed} + 100 x condition + training seed`).")
TIMING = ("Training time per seed, wall and CPU (user + system over every thread) on {cores}. "
          "The wall time depends on what else the machine ran: the 1-minute load "
          "average at the start and end of each training says (a training on 2 threads adds "
          "about 2). CPU / 2 is what two idle cores would take. Target: <= {target:g} min per "
          "seed on 2 cores.")
TESTS = ("Each flight: airtime, altitude RMS error, share of the airborne time upside down, "
         "share of the commands at a limit of their range (`command_limit_fraction`: a "
         "bang-bang controller scores near 1), the RMS change of the commands per control step "
         "(range fractions), the tilt (angle of body up from world up: mean and 95th "
         "percentile), the mean |rate of turn| about the vertical at the control steps (what "
         "`w_turn` costs: it counts the body's yaw wobble at the wing beat too) and the heading "
         "rate (mean |net heading change| per 1 s: circling), the horizontal drift (RMS) and "
         "the wing drives' mechanical power per body mass.")
WING = ("The wing motion: training seed 0's controller in still air, every physics step "
        "recorded for {seconds:g} s after {after:g} s of flight{airborne}. From the hinge "
        "angles: the beat frequency, the flap amplitudes (first harmonic), the hind wings' lead "
        "over the fore wings (first harmonics' phase difference) and the pitch at mid-stroke as "
        "the angle of attack to the stroke plane; the stroke plane is the model's (fixed, "
        "{plane:g} deg to the body's long axis), beside the published kinematics "
        "(REFERENCE.md). The quasi-steady wing law has no wake capture and no fore-hind "
        "interaction, so nothing in it rewards any particular phase.")
ABLATION = ("The ablation: the preset with one fitness term, or its extended observations (the "
            "seed's 9 inputs instead of the airspeed set's 16), removed at a time (the upright "
            "gate, which it also sets, was ablated for the seed's flyer in section 7), trained "
            "with training seed 0 only for {gens} of the preset's {full} generations ({n} seed "
            "per arm, for CPU), beside the preset's own seed-0 "
            "controller after as many generations (its checkpoint), each tested as above but "
            "for {seconds:g} s (the gust at {gust_at:g} s), in still air and in the 3 m/s "
            "wind. One seed per arm tells a large effect from none, not a small one from noise.")

POWER = ("Sun & Lan's 37 W/kg is the mechanical power per body mass of their CFD hover, \"mainly "
         "contributed by the aerodynamic power\" (the rest the wings' inertia); the drives' "
         "power here is the positive work of the wing hinges (`tombo.wings`) on the model's "
         "quasi-steady air, negative work not returned, so over steady beats it is at least the "
         "model's own aerodynamic power (the inertial work sums to zero over a beat).")
READING = ("What each term (and the extended observations) bought at this seed, read from the "
           "table (the arm without it against the preset at as many generations): a fall the "
           "preset does not make, and each figure of two whole flights that is more than "
           "{ratio:g} x worse without it and differs by more than a floor ({floors}); what it "
           "cost: the same the other way (a fall the arm does not make, or a "
           "figure better without it). Smaller differences are not read, at one seed.")

NO_ABLATION = ("Not run in this report (`tombo_experiments.dragonfly.ABLATION_IN_FULL_RUN` is "
               "off). The arms (`tombo_experiments.dragonfly.ABLATION`, each training seed 0 "
               "for {gens} generations beside the preset's own checkpoint; `--quick` runs the "
               "first): {arms}.")


def _verdict(met: bool) -> str:
    return "met" if met else "missed"


def _f(x: float | None, fmt: str) -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, fmt)


def _flight_row(f: Flight) -> str:
    return (f"| {f.seed} | {f.airtime_s:.1f} | {_f(f.altitude_rmse_m, '.3f')} | "
            f"{_f(100 * f.upside_down_fraction, '.1f')} | {_f(f.command_limit_fraction, '.3f')} | "
            f"{_f(f.command_rate_rms, '.4f')} | {_f(f.tilt_mean_deg, '.0f')} / "
            f"{_f(f.tilt_p95_deg, '.0f')} | {_f(f.turn_rate_mean, '.1f')} / "
            f"{_f(f.heading_rate, '.2f')} | "
            f"{_f(f.drift_rms_m, '.1f')} | {_f(f.power_w_per_kg_mean, '.1f')} / "
            f"{_f(f.power_w_per_kg_peak, '.1f')} |")


HEAD = ("| seed | airtime [s] | altitude RMS [m] | upside down [%] | commands at a limit | "
        "command change RMS | tilt mean / p95 [deg] | turn rate / heading rate [rad/s] | "
        "drift RMS [m] | "
        "power mean / peak [W/kg] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")


def whole(f: Flight, seconds: float) -> bool:
    return f.airtime_s >= seconds - 1e-6


def still_ok(f: Flight, seconds: float) -> bool:
    return whole(f, seconds) and f.altitude_rmse_m <= TARGET_STILL_RMSE_M and \
        f.upside_down_fraction == 0.0


def wind_ok(f: Flight, seconds: float) -> bool:
    return whole(f, seconds) and f.altitude_rmse_m <= TARGET_WIND_RMSE_M


# the ablation's reading: each arm against the preset at as many generations, measure by measure
# (lower is better for each); at one seed per arm, a ratio within EFFECT_RATIO either way, or a
# difference within the measure's floor, is read as no effect shown
EFFECT_RATIO = 1.5
READ_MEASURES = (  # (label, condition, Flight attribute, floor, its unit, format)
    ("altitude RMS in still air", 0, "altitude_rmse_m", 0.02, " m", ".3f"),
    ("altitude RMS in the wind", 1, "altitude_rmse_m", 0.02, " m", ".3f"),
    ("command change per step", 0, "command_rate_rms", 0.005, "", ".3f"),
    ("commands at a limit", 0, "command_limit_fraction", 0.01, "", ".3f"),
    ("heading rate", 0, "heading_rate", 0.5, " rad/s", ".1f"),
    ("tilt", 0, "tilt_mean_deg", 2.0, " deg", ".0f"),
)


def ablation_reading(name: str, arm: list[Flight], base: list[Flight], seconds: float) -> str:
    """What removing one term did, from the two arms' flights ([still air, wind] each): a fall
    the preset does not make, then each measure that moved beyond ``EFFECT_RATIO`` and its
    floor (worse without the term: what the term buys; better: what it costs)."""
    buys, costs = [], []
    for i, where in enumerate(("still air", "the wind")):
        if not whole(arm[i], seconds) and whole(base[i], seconds):
            buys.append(f"staying up in {where} (without it the flyer falls at "
                        f"{arm[i].airtime_s:.1f} s)")
        elif whole(arm[i], seconds) and not whole(base[i], seconds):
            costs.append(f"staying up in {where} (the preset falls at {base[i].airtime_s:.1f} s, "
                         "without the term it stays up)")
    for label, i, key, floor, _, fmt in READ_MEASURES:
        if not (whole(arm[i], seconds) and whole(base[i], seconds)):
            continue  # a fall says more than the figures of its part flight
        a, b = getattr(arm[i], key), getattr(base[i], key)
        if not (np.isfinite(a) and np.isfinite(b)) or abs(a - b) <= floor:
            continue
        said = f"{label} ({format(b, fmt)} with it, {format(a, fmt)} without)"
        if a > EFFECT_RATIO * b:
            buys.append(said)
        elif b > EFFECT_RATIO * a:
            costs.append(said)
    term = name.removeprefix("no ")
    text = f"The {term}: "
    text += ("buys " + "; ".join(buys)) if buys else "no gain shown at this seed"
    if costs:
        text += "; costs " + "; ".join(costs)
    return text + "."


def _against(label: str, value: float, key: str, unit: str, fmt: str = ".0f") -> str:
    """One learned figure beside the published ones of ``key`` (their range over the sources
    that give it): within it, or how far below or above."""
    published = [k[key] for _, k in PUBLISHED if key in k]
    lo, hi = min(published), max(published)
    told = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
    if not np.isfinite(value):
        return f"{label} not measured (published {told} {unit})"
    if key == "hind_lead_deg":  # a phase: the published leads lie in 0-360
        value %= 360.0
    value = float(format(value, fmt))  # as shown: a figure shown at a bound is within
    if lo <= value <= hi:
        where = "within it" if lo < hi else "the same"
    else:
        where = f"{format(abs(value - (lo if value < lo else hi)), fmt)} {unit} " + \
            ("below" if value < lo else "above")
    return f"{label} {format(value, fmt)} {unit} (published {told} {unit}: {where})"


def wing_reading(wm: dict) -> str:
    """The seed-0 wing motion beside the published kinematics, figure by figure."""
    amp, down, up = wm["flap_amplitude_deg"], wm["attack_down_deg"], wm["attack_up_deg"]
    parts = [_against("beat frequency", wm["frequency_hz"], "frequency_hz", "Hz", ".1f"),
             _against("fore flap amplitude", amp["fore_left"], "flap_amplitude_deg", "deg"),
             _against("hind flap amplitude", amp["hind_left"], "hind_flap_amplitude_deg", "deg"),
             _against("hind lead", wm["hind_lead_deg"], "hind_lead_deg", "deg"),
             _against("fore angle of attack at mid-downstroke", down["fore_left"],
                      "attack_down_deg", "deg"),
             _against("the hind wing's", down["hind_left"], "attack_down_deg", "deg"),
             _against("fore angle of attack at mid-upstroke", up["fore_left"], "attack_up_deg",
                      "deg"),
             _against("the hind wing's", up["hind_left"], "attack_up_deg", "deg")]
    return ("Beside the published figures (the stroke plane is the model's, not learned): "
            + "; ".join(parts) + ".")


def markdown(r: dict, out: Path, figs: dict, wall_s: float) -> list[str]:
    c = r["preset"]
    seconds = r["seconds"]
    took = f"{wall_s / 60:.0f} min" if wall_s >= 120 else f"{wall_s:.0f} s"
    lines = [f"## 9. {TITLE} - {took}", ""]
    if wall_s < 0.5 * sum(t.wall_s for t in r["main"]["trained"]):
        lines += ["(This run reused the section's trainings and test flights, made earlier by "
                  "the same code into the same directory; their own times are below.)", ""]
    if r["quick"]:
        lines += ["> **Quick mode**: tiny budgets; the numbers only check that the pipeline "
                  "runs.", ""]
    w, t, n, ep = c["wind"], c["task"], c["network"], c["episode"]
    trim = ", ".join(f"{x:g}" for x in n["dragonfly_trim"])
    slow = n.get("offset_filter", 0.0) > 0.0  # the filtered offsets' three inputs
    lines += [INTRO.format(
        population=c["population"], generations=c["generations"], episode=ep["seconds"],
        evaluations=ep["evaluations"], wlo=w["random_speed"][0], whi=w["random_speed"][1],
        dlo=w["random_directions"][0], dhi=w["random_directions"][1],
        turbulence=w["turbulence"], gust=w["random_gust"],
        wind_from=c["curriculum"]["wind_from"], ramp=c["curriculum"]["ramp_generations"],
        observations=n["observations"],
        inputs=f"{observations.size(n['observations'], slow)} inputs: "
        + ", ".join(observations.names(n["observations"], slow)),
        trim=f"({trim}: Hz, rad, rad, rad, rad, rad)",
        tol=t["tolerance"], w_wide=t["w_wide"], wide_tol=t["wide_tolerance"],
        gate=str(t["upright_gate"]).lower(), w_rate=t["w_command_rate"], w_turn=t["w_turn"],
        scale=t["turn_scale"], seconds=seconds, test_seed=TEST_SEED), ""]

    trained = r["main"]["trained"]
    recorded = {k.cores for k in trained}
    if None in recorded:
        cores = (f"{os.cpu_count()} cores (those of the machine that wrote this report; the "
                 "trainings' own were not recorded)")
    else:
        cores = " or ".join(str(n) for n in sorted(recorded)) + " cores"
    timing = TIMING.format(cores=cores, target=TARGET_TRAIN_S / 60)
    lines += ["### Training", "", timing, "",
              "| seed | generations | wall [min] | CPU [min] | CPU / 2 [min] | load at start / "
              "end | kept fitness |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for k in trained:
        cpu = "-" if k.cpu_s is None else f"{k.cpu_s / 60:.1f}"
        half = "-" if k.cpu_s is None else f"{k.cpu_s / 120:.1f}"
        load = "-" if k.load is None else f"{k.load[0]:.1f} / {k.load[1]:.1f}"
        lines.append(f"| {k.seed} | {k.generations} | {k.wall_s / 60:.1f} | {cpu} | {half} | "
                     f"{load} | {k.best_fitness:.0f} |")
    walls = [k.wall_s for k in trained]
    halves = [k.cpu_s / 2 for k in trained if k.cpu_s is not None]
    lines += ["", f"Longest wall time {max(walls) / 60:.1f} min"
              + (f", longest CPU / 2 {max(halves) / 60:.1f} min" if halves else "")
              + f": target <= {TARGET_TRAIN_S / 60:g} min per seed: wall **"
              + _verdict(max(walls) <= TARGET_TRAIN_S) + "**"
              + (f", CPU / 2 **{_verdict(max(halves) <= TARGET_TRAIN_S)}**" if halves else "")
              + ".", ""]
    if "dragonfly_fitness" in figs:
        lines += [f"![fitness]({rel(figs['dragonfly_fitness'], out)})", ""]

    lines += ["### Tests", "", TESTS, ""]
    tests = r["main"]["tests"]
    names = list(tests)
    for k, name in enumerate(names):
        flights = tests[name]
        lines += [f"**{name}** ({seconds:g} s):", "", *HEAD]
        lines += [_flight_row(f) for f in flights]
        lines.append("")
        if k == 0:
            ok = sum(still_ok(f, seconds) for f in flights)
            lines += [f"Target (still air): {len(flights)} of {len(flights)} stay up the whole "
                      f"test with altitude RMS <= {TARGET_STILL_RMSE_M:g} m and 0 % upside "
                      f"down: {ok} of {len(flights)}: **{_verdict(ok == len(flights))}**.", ""]
        elif k == 1:
            ok = sum(wind_ok(f, seconds) for f in flights)
            need = min(TARGET_WIND_SEEDS, len(flights))
            lines += [f"Target (wind {name.split(',')[0][5:]}, outside the training "
                      f"directions, its own turbulence, a gust across it): {need} of "
                      f"{len(flights)} stay up the whole test within {TARGET_WIND_RMSE_M:g} m "
                      f"RMS: {ok} of {len(flights)}: **{_verdict(ok >= need)}**.", ""]
        else:
            ok = sum(wind_ok(f, seconds) for f in flights)
            lines += [f"Reported (no target): {ok} of {len(flights)} stay up the whole test "
                      f"within {TARGET_WIND_RMSE_M:g} m RMS.", ""]
        key = f"dragonfly_paths_{k}"
        if key in figs:
            lines += [f"![paths, {name}]({rel(figs[key], out)})", ""]
    still = tests[names[0]]
    powers = [f.power_w_per_kg_mean for f in still if np.isfinite(f.power_w_per_kg_mean)]
    if powers:
        p = float(np.median(powers))
        lines += [f"Hover power (still air, median of the seeds' mean drive power over the "
                  f"airborne flight): **{p:.1f} W/kg** of body mass, {p / SUN_LAN_W_PER_KG:.2f} "
                  f"x Sun & Lan 2004's {SUN_LAN_W_PER_KG:g} W/kg (range "
                  f"{min(powers):.1f}-{max(powers):.1f}). " + POWER, ""]

    wm = r["wing"]
    lines += ["### Wing motion beside the published kinematics", "",
              WING.format(seconds=wm["seconds"], after=wm["after_s"],
                          airborne="" if wm["airborne"] else " (it touched the ground within "
                          "the recording: the figures are of a falling flyer)",
                          plane=wm["stroke_plane_deg"]), ""]
    lines += ["| | stroke plane [deg] | frequency [Hz] | flap amplitude fore / hind [deg] | "
              "hind lead [deg] | attack down fore / hind [deg] | attack up fore / hind [deg] |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    if np.isfinite(wm.get("frequency_hz", float("nan"))) and "flap_amplitude_deg" in wm:
        amp, down, up = wm["flap_amplitude_deg"], wm["attack_down_deg"], wm["attack_up_deg"]
        lines.append(f"| this controller (seed 0) | {wm['stroke_plane_deg']:g} | "
                     f"{wm['frequency_hz']:.1f} | {amp['fore_left']:.0f} / {amp['hind_left']:.0f}"
                     f" | {wm['hind_lead_deg']:.0f} (right: {wm['hind_lead_right_deg']:.0f}) | "
                     f"{down['fore_left']:.0f} / {down['hind_left']:.0f} | "
                     f"{up['fore_left']:.0f} / {up['hind_left']:.0f} |")
        reading = wing_reading(wm)
    else:
        reading = ""
        lines.append("| this controller (seed 0) | - | no beat found | - | - | - | - |")
    for source, k in PUBLISHED:
        def cell(key, k=k):
            return f"{k[key]:g}" if key in k else "-"
        amp = (f"{k['flap_amplitude_deg']:g} / {k['hind_flap_amplitude_deg']:g}"
               if "flap_amplitude_deg" in k else "-")
        attack_down = f"{cell('attack_down_deg')}" if "attack_down_deg" in k else "-"
        attack_up = f"{cell('attack_up_deg')}" if "attack_up_deg" in k else "-"
        lines.append(f"| {source} | {cell('stroke_plane_deg')} | {cell('frequency_hz')} | {amp} "
                     f"| {cell('hind_lead_deg')} | {attack_down} | {attack_up} |")
    lines.append("")
    if reading:
        lines += [reading, ""]
    if "dragonfly_wing" in figs:
        lines += [f"![wing motion]({rel(figs['dragonfly_wing'], out)})", ""]

    lines += ["### Ablation of the fitness terms and the observations", ""]
    if not r["ablation"]:
        arms = "; ".join(f"{name} ({', '.join(f'`{k}` = {v!r}' for k, v in o.items())})"
                         for name, o in ABLATION_ARMS.items())
        lines += [NO_ABLATION.format(arms=arms, gens=ABLATION_GENERATIONS), ""]
        return lines
    lines += [ABLATION.format(n=1, gens=r["ablation_generations"], full=c["generations"],
                              seconds=r["ablation_seconds"],
                              gust_at=min(150.0, r["ablation_seconds"] / 2)), "",
              "| arm | still air: airtime [s] / RMS [m] / upside down [%] | wind: airtime [s] / "
              "RMS [m] | commands at a limit | command change RMS | tilt mean [deg] | turn rate / "
              "heading rate [rad/s] | training wall [min] |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    b = r["ablation_base"]
    arms = {f"the preset (seed 0) at generation {r['ablation_generations']}":
            ({k: v[0] for k, v in b["tests"].items()}, b["trained"][0])}
    for name, a in r["ablation"].items():
        arms[name] = ({k: v[0] for k, v in a["tests"].items()}, a["trained"][0])
    for name, (flights, k) in arms.items():
        s, wnd = flights[names[0]], flights[names[1]]
        lines.append(f"| {name} | {s.airtime_s:.1f} / {_f(s.altitude_rmse_m, '.3f')} / "
                     f"{_f(100 * s.upside_down_fraction, '.1f')} | {wnd.airtime_s:.1f} / "
                     f"{_f(wnd.altitude_rmse_m, '.3f')} | {_f(s.command_limit_fraction, '.3f')} | "
                     f"{_f(s.command_rate_rms, '.4f')} | {_f(s.tilt_mean_deg, '.0f')} | "
                     f"{_f(s.turn_rate_mean, '.1f')} / {_f(s.heading_rate, '.2f')} | "
                     f"{k.wall_s / 60:.1f} |")
    lines[-len(arms)] = lines[-len(arms)].rsplit("|", 2)[0] + "| (part of the run above) |"
    lines += ["", "(commands at a limit, command change, tilt and turn rate: in the still-air "
              "test.)", "", READING.format(ratio=EFFECT_RATIO, floors=", ".join(
                  f"{label} {floor:g}{unit}" for label, _, _, floor, unit, _ in READ_MEASURES)),
              ""]
    pair = [[flights[names[0]], flights[names[1]]] for flights, _ in arms.values()]
    for name, flights in zip(r["ablation"], pair[1:], strict=True):
        lines.append("- " + ablation_reading(name, flights, pair[0], r["ablation_seconds"]))
    return lines + [""]
