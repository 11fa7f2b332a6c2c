"""Sections 3b and 5b of REPORT.md (parity with the seed, ``tombo_experiments.parity``): their
Markdown, from templates over the measured results. Every number comes from the run's
``ParityResults``; the seed's are quoted from the paper."""

from __future__ import annotations

import math

import numpy as np

from tombo_experiments.markdown import rel
from tombo_experiments.parity import (
    NOT_VARIED,
    PAPER_AIRTIME_S,
    VARIATIONS,
    WIND,
    WIND_TRAININGS,
    ParityResults,
    baseline_name,
    holm,
    rank_sum_p,
    reach,
    upper_bound,
)

SIGNIFICANCE = 0.05  # a variation "moves" the airtime at a two-sided rank-sum p below this
TITLE_3B = "Twelve outputs over more training seeds, and the seed's open choices"
TITLE_5B = "Wind as the seed wrote it: a steady wind"

INTRO_3B = ("Experiment 3 at {g} generations with {n} training seeds ({seeds}) instead of 3: "
            "`paper-12`, the seed's flyer unchanged, trained in uniform drag; each run's best "
            "controller flies the seed's test ({t:g} s in random drag, test seed 1000 + "
            "training seed).")
DISTRIBUTION = ("Test airtime over the {n} seeds: median **{median:.1f} s**, quartiles "
                "{q1:.1f}-{q3:.1f} s, range {lo:.1f}-{hi:.1f} s. The paper's ~{paper:g} s: "
                "**{k} of {n}** seeds flew at least that long{where}. If the paper's one run was "
                "a draw from this distribution, the chance of a draw of {paper:g} s or more is "
                "at most {bound:.0%} (one-sided 95 % Clopper-Pearson bound from {k} of {n}).")
VARIED = ("The choices the seed leaves open, each varied alone (one config key; everything else "
          "`paper-12`), trained with the first training seeds (0, 1, ...) and flown in the same "
          "test. \"p\" is "
          "the exact two-sided rank-sum (Mann-Whitney) p-value of the variation's airtimes "
          "against the {n} `paper-12` seeds above; a choice \"moves\" the airtime at p < "
          "{alpha:g}. With few seeds against {n} only a large shift can show: the smallest p that "
          "m seeds can give is 2 / C({n} + m, m), and one seed can show none.")
NOT_VARIED_TEXT = ("Not varied in this run (each would need its own trainings): {rest}.")
INTRO_5B = ("Seed §6 implements wind as \"model velocity + wind speed\": each drag point's air "
            "velocity is its velocity less a steady wind, and nothing else; section 5 adds "
            "moderate Dryden turbulence, which the seed never names (its intensity is that of a "
            "15 m/s wind). {trained}The {n} controllers of section 3b (trained in still air) fly "
            "the seed's test in a steady {speed:g} m/s wind along x with no turbulence and, as a "
            "variant, with the wind's own turbulence (`--turbulence wind`: MIL-F-8785C's "
            "low-altitude intensities for the steady wind's speed).")
TRAINED_5B = {  # WindTraining.wind -> what the intro says of its training
    "steady": "`paper-12` trained for {g} generations in the steady wind flies the seed's test in "
              "it, as the seed's experiment 5 was written ({m} training seeds). ",
    "steady + turbulence wind": "As a variant, `paper-12` trained for {g} generations in the "
                                "steady wind with its own turbulence flies the test in that wind "
                                "({m} training seeds). ",
}
TRAINED_VS_STILL = ("Trained in the wind against trained in still air, in the same test ({label}): "
                    "median {a:.1f} s against {b:.1f} s, rank-sum p = {p}: {verdict}.")
SEED_WIND = ("\"we implemented wind as model velocity + wind speed, but the simulation exploded "
             "numerically and the experiment failed\" (§6)")


def _seeds(pairs) -> str:
    s = [seed for seed, _ in pairs]
    return f"{s[0]}-{s[-1]}" if len(s) > 1 and s == list(range(s[0], s[-1] + 1)) else \
        ", ".join(map(str, s))


def _range(values) -> str:
    v = np.asarray(values, float)
    if len(v) == 0:
        return "n/a"
    return f"{np.median(v):.1f} [{v.min():.1f} - {v.max():.1f}]"


def verdict_3(r: ParityResults) -> str:
    """The verdict of section 3's 120-generation airtime row, from the 3b distribution."""
    k, n = reach(PAPER_AIRTIME_S, r.airtimes(r.baseline))
    if n == 0:
        return "n/a"
    return (f"{'misses' if 2 * k < n else 'matches'} the seed's ~{PAPER_AIRTIME_S:g} s: "
            f"{k} of {n} training seeds reach it (section 3b)")


def _where(airtimes, paper: float) -> str:
    a = np.asarray(airtimes, float)
    if np.all(a < paper):
        return (f"; it lies above every one of them, {paper / np.median(a):.1f}x the median and "
                f"{paper - a.max():.1f} s beyond the longest")
    if np.all(a >= paper):
        return "; it lies below every one of them"
    return f"; {np.mean(a < paper):.0%} of the seeds fell sooner"


def p_text(p: float) -> str:
    """A p-value: two decimals, or below 0.1 two significant digits (0.00067, not 0.00), three
    where two would put it on the other side of SIGNIFICANCE (0.0496, not 0.05)."""
    if p >= 0.1:
        return f"{p:.2f}"
    text = f"{p:.2g}"
    return text if (float(text) < SIGNIFICANCE) == (p < SIGNIFICANCE) else f"{p:.3g}"


def _moves(p: float, median: float, base: float, m: int, n: int, what: str = "moves it") -> str:
    if p >= SIGNIFICANCE:
        return (f"no shift shown (with {m} seed{'s' if m != 1 else ''} the smallest p is "
                f"{p_text(2 / math.comb(n + m, m))})")
    return f"{what}: " + ("longer" if median > base else "shorter")


def section_3b(r: ParityResults, out, figs: dict) -> list[str]:
    base = r.airtimes(r.baseline)
    n = len(base)
    k, _ = reach(PAPER_AIRTIME_S, base)
    lines = [f"## 3b. {TITLE_3B}", "",
             INTRO_3B.format(g=r.generations, n=n, seeds=_seeds(r.baseline), t=r.test_seconds), "",
             "| training seed | best training fitness | test airtime [s] | altitude RMS error "
             "while airborne [m] | mean body up . world up | yaw rate while airborne [rad/s] |",
             "| --- | --- | --- | --- | --- | --- |"]
    for seed, f in r.baseline:
        lines.append(f"| {seed} | {r.fitness[baseline_name(seed)]:,.2f} | {f.airtime_s:.2f} "
                     f"| {f.altitude_rmse_m:.2f} | {f.mean_up_dot:.2f} | {f.yaw_rate:.2f} |")
    q1, median, q3 = np.percentile(base, [25, 50, 75])
    lines += ["", DISTRIBUTION.format(n=n, median=median, q1=q1, q3=q3, lo=base.min(),
                                      hi=base.max(), paper=PAPER_AIRTIME_S, k=k,
                                      where=_where(base, PAPER_AIRTIME_S),
                                      bound=upper_bound(k, n)), ""]
    ran = [v for v in VARIATIONS if r.variations.get(v.key)]
    ps = p_values(r, ran, base)
    if ran:
        lines += [VARIED.format(n=n, alpha=SIGNIFICANCE), "",
                  "| choice | `paper-12` (kept) | reading tried | config | test airtime per "
                  "training seed [s] | median [s] | p | verdict | reaches ~90 s |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for v in ran:
            pairs = r.variations[v.key]
            a = r.airtimes(pairs)
            p = ps[v.key]
            same = np.median([f.airtime_s for s, f in r.baseline
                              if s in {seed for seed, _ in pairs}])
            per_seed = ", ".join(f"{f.airtime_s:.1f}" + (
                " (the whole test)" if f.airtime_s >= r.test_seconds - 1e-9 else "")
                for _, f in pairs)
            hits, m = reach(PAPER_AIRTIME_S, a)
            lines.append(f"| {v.choice} | {v.default} | {v.reading} | `{v.label}` | {per_seed} | "
                         f"{np.median(a):.1f} (`paper-12`, the same seeds: {same:.1f}) | "
                         f"{p_text(p)} | {_moves(p, np.median(a), median, m, n)} | {hits} of {m} |")
        longest = max(f.airtime_s for v in ran for _, f in r.variations[v.key])
        by = [f"`{v.label}`" for v in ran
              if any(f.airtime_s >= longest - 1e-9 for _, f in r.variations[v.key])]
        lines += ["", f"Longest test flight of any reading: {longest:.1f} s"
                  + (", the whole test," if longest >= r.test_seconds - 1e-9 else "")
                  + f" with {', '.join(by)}; "
                  + ("none reaches" if longest < PAPER_AIRTIME_S else "it reaches")
                  + f" the paper's ~{PAPER_AIRTIME_S:g} s. " + _kept(r, ran, base, ps), ""]
        family = family_text(ran, ps)
        lines += [family, ""] if family else []
    rest = [v for v in VARIATIONS if not r.variations.get(v.key)]
    skipped = [f"{v.choice} ({v.reading})" for v in rest] + list(NOT_VARIED)
    if skipped:
        lines += [NOT_VARIED_TEXT.format(rest="; ".join(skipped)), ""]
    if "parity_airtime" in figs:
        lines += [f"![airtime]({rel(figs['parity_airtime'], out)})", ""]
    if r.walls:
        lines += [walls_text(r), ""]
    return lines


def walls_text(r: ParityResults) -> str:
    """The training walls of the runs, by group (metrics.csv's wall_s at the last generation)."""
    baseline = {baseline_name(seed) for seed, _ in r.baseline}
    base = [w for name, w in r.walls.items() if name in baseline]
    rest = [w for name, w in r.walls.items() if name not in baseline]
    text = (f"Training wall time per {r.generations}-generation run (metrics.csv's `wall_s`): "
            f"`paper-12` median {np.median(base):.0f} s [{min(base):.0f} - {max(base):.0f}] "
            f"over {len(base)} runs")
    if rest:
        text += (f"; the variations and wind trainings median {np.median(rest):.0f} s "
                 f"[{min(rest):.0f} - {max(rest):.0f}] over {len(rest)} "
                 f"run{'s' if len(rest) != 1 else ''}")
    return text + f"; {sum(r.walls.values()) / 3600:.1f} h of training in all."


def p_values(r: ParityResults, ran, base) -> dict[str, float]:
    """Each reading's rank-sum p against the baseline airtimes ``base``, by Variation.key
    (computed once: an exact p enumerates every split, 184,756 of them for 10 seeds against 10)."""
    return {v.key: rank_sum_p(r.airtimes(r.variations[v.key]), base) for v in ran}


def family_text(ran, ps: dict[str, float]) -> str:
    """The readings' p-values (``p_values``) as one family: which shifts survive Holm's
    correction; "" for fewer than two readings (no family)."""
    if len(ran) < 2:
        return ""
    shown = [v.key for v in ran if ps[v.key] < SIGNIFICANCE]
    kept = [v.key for v, ok in zip(ran, holm([ps[v.key] for v in ran], SIGNIFICANCE),
                                   strict=True) if ok]
    text = (f"Taken together the {len(ran)} readings are {len(ran)} tests, so a p below "
            f"{SIGNIFICANCE:g} in one of them can come by chance: at a family-wise "
            f"{SIGNIFICANCE:g} (Holm's step-down test) the smallest p must be below "
            f"{p_text(SIGNIFICANCE / len(ran))}. ")
    if not shown:
        return text + "No reading shows a shift even alone."
    names = ", ".join(f"`{k}`" for k in kept) if kept else "none"
    return text + (f"Of the shifts shown alone ({', '.join(f'`{k}`' for k in shown)}), "
                   f"{names} survive{'s' if len(kept) == 1 else ''} it.")


def _kept(r: ParityResults, ran, base, ps: dict[str, float]) -> str:
    """Which readings replace a paper default: one at least as faithful to the text that
    flies longer, its shift (``p_values``) surviving Holm's correction over all the readings;
    none otherwise."""
    survive = holm([ps[v.key] for v in ran], SIGNIFICANCE)
    better = [v for v, ok in zip(ran, survive, strict=True) if v.as_faithful and ok
              and np.median(r.airtimes(r.variations[v.key])) > np.median(base)]
    if better:
        return ("At least as faithful to the text and longer: " + ", ".join(
            v.reading for v in better) + "; the `paper-*` presets keep their readings "
            "until more seeds confirm it.")
    return ("No reading is both at least as faithful to the text and shown to fly longer (its "
            "shift surviving the correction below): the `paper-*` presets keep their readings.")


def section_5b(r: ParityResults, out, figs: dict) -> list[str]:
    still = r.baseline
    along = f"{WIND[0]:g} m/s along x"
    seed_wind = WIND_TRAININGS[0].wind  # the seed's experiment 5: its quote's row
    rows = [("still air", "still air (section 3b)", still, "-")]
    for label, pairs in r.wind.items():
        trained = r.wind_trained.get(label)
        rows.append((f"{label} ({along})", "still air (section 3b)", pairs,
                     SEED_WIND if label == seed_wind and not trained else "-"))
        if trained:
            rows.append((f"{label} ({along})", f"{label} ({along})", trained,
                         SEED_WIND if label == seed_wind else "-"))
    g = r.generations
    intro = "".join(TRAINED_5B[w.wind].format(g=g, m=len(r.wind_trained[w.wind]))
                    for w in WIND_TRAININGS if r.wind_trained.get(w.wind))
    lines = [f"## 5b. {TITLE_5B}", "",
             INTRO_5B.format(trained=intro, n=len(still), speed=float(np.linalg.norm(WIND))), "",
             "| test wind | trained in | airtime [s]: median [min - max] | flew the whole test "
             "| altitude RMS error while airborne [m] | failed simulations | airtime per "
             "training seed [s] | seed (paper) | verdict |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for test, trained_in, pairs, quote in rows:
        a = r.airtimes(pairs)
        failed = sum(f.failed for _, f in pairs)
        whole = int(np.sum(a >= r.test_seconds - 1e-9))
        verdict = "-" if quote == "-" else (
            "beats: the simulation ran" if failed == 0 else "simulations failed")
        per_seed = ", ".join(f"{seed}: {f.airtime_s:.1f}" for seed, f in pairs)
        lines.append(f"| {test} | {trained_in} | {_range(a)} | {whole} of {len(a)} | "
                     f"{_range([f.altitude_rmse_m for _, f in pairs])} | {failed} | {per_seed} "
                     f"| {quote} | {verdict} |")
    lines.append("")
    for label, pairs in r.wind_trained.items():
        a, b = r.airtimes(pairs), r.airtimes(r.wind[label])
        p = rank_sum_p(a, b)
        verdict = _moves(p, np.median(a), np.median(b), len(a), len(b),
                         what="training in the wind moves it")
        lines += [TRAINED_VS_STILL.format(label=label, a=np.median(a), b=np.median(b),
                                          p=p_text(p), verdict=verdict), ""]
    untrained = [w.wind for w in WIND_TRAININGS if not r.wind_trained.get(w.wind)]
    if untrained:
        lines += [f"Not trained in this run: {', '.join(untrained)} (flown by the still-air "
                  "controllers only).", ""]
    return lines
