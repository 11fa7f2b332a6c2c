"""Parity with the seed, measured properly (``tombo reproduce --only parity``; issue 18.4).

    tombo reproduce --only parity --out DIR          # train what is missing, test, report
    python -m tombo_experiments.parity_train --out DIR   # the trainings alone, in order

1. Experiment 3b over ``BASELINE_SEEDS`` training seeds instead of 3: paper-12, 120 generations,
   the seed's flyer unchanged; each best controller flown in the seed's test (120 s in random
   drag, test seed 1000 + training seed, as ``Reproduction.test``): the airtime distribution and
   where the paper's ~90 s falls in it.
2. The choices the seed leaves open, each varied alone (``VARIATIONS``: one config key each,
   the rest paper-12), trained with the first ``Variation.seeds`` training seeds and tested in
   the same test.
3. Experiment 5 as the seed wrote it (§6: the air velocity is "model velocity + wind speed", a
   steady wind, nothing else): ``WIND_TRAININGS``: paper-12 trained in the steady wind ``WIND``
   (no turbulence) and tested in it, and as a variant trained and tested with the wind's own
   Dryden turbulence (``--turbulence wind``: intensities from the steady wind's speed); beside
   them the baseline controllers (trained in still air) flown in both winds.

Runs land in ``DIR/runs`` (``paper-12-seedS`` as experiment 3's, ``parity-KEY-seedS``); a run
whose config matches is reused, an unfinished one resumed (``parity-KEY-seedS`` also for
``WIND_TRAININGS``' keys). Test flights are cached beside their
trajectories (``DIR/flights/NAME.json``, keyed by the controller file's digest and the test), so
a second report costs no flight.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from pathlib import Path

import numpy as np

from tombo.io import write_text
from tombo_experiments.flight import Flight

BASELINE_SEEDS = 10  # experiment 3b: training seeds 0-9
PAPER_AIRTIME_S = 90.0  # seed §5, Fig. 5: "about 90 s" at 120 generations, 12 outputs
WIND = (2.0, 0.0, 0.0)  # [m/s] experiment 5's steady wind, the speed of the report's section 5


@dataclasses.dataclass(frozen=True)
class Variation:
    key: str  # run names: parity-KEY-seedS
    overrides: dict  # config keys set, the rest paper-12's
    choice: str  # what is varied: the seed's open choice
    default: str  # the paper preset's reading
    reading: str  # the other reading, and why it is plausible
    # is the other reading at least as faithful to the seed's text as the preset's? (only such
    # a reading may replace a paper default, and only where it flies longer)
    as_faithful: bool
    # training seeds 0 .. seeds-1: the plan's budget for it (a 120-generation paper-12 run takes
    # ~4.5 min on 2 idle cores; the plan is what was trained for the report; 0: not yet, the
    # report lists it as not varied)
    seeds: int

    @property
    def label(self) -> str:
        """The config it sets: ``air.cd = 2.0``."""
        return ", ".join(f"{k} = {json.dumps(v)}" for k, v in self.overrides.items())


# The seed's open choices (SUMMARY.md, "Not given by the paper"), each varied alone, in the order
# they train (after the steady wind, ``STUDIES``): C_D first (every force of Eq. 1 scales with
# it: the likeliest to move the airtime), the others as the budget allows, each over 3 seeds at
# first (enough for a rank-sum test to show a large shift alone); then C_D, whose 3 seeds
# reached ~90 s twice, over all 10 of the baseline's, and the three whose 3 seeds each showed a
# shift alone over 5 (enough for the shift to survive Holm's correction: 2 / C(15, 5) = 0.0007);
# then, over 5 too, the clipped outputs (as faithful, longer at p 0.049 alone) and the binary
# tournament (one of its 3 flew the whole test); then the clipped outputs over all 10 (2 of its
# 5 reached ~90 s), the 60.6 Hz control (p 0.013 over 5, short of Holm's correction) and the
# held twist; then sigma 0.1 and the binary tournament; then the logistic hidden units; then
# the uniform mutation, the roulette selection, the single elite and the wide amplitude: every
# reading over all 10.
VARIATIONS = (
    Variation("cd2", {"air.cd": 2.0}, "drag coefficient C_D (Eq. 1 names it, gives no value)",
              "1.2: a square flat plate broadside to the flow (1.17-1.28)",
              "2.0: a flat plate broadside in two-dimensional flow (1.98), the long-wing limit",
              False, 10),  # the seed's boxes are short plates (the wings' aspect ratio ~3.4)
    Variation("control60", {"episode.control_dt": 0.0165}, "control rate",
              "100 Hz, from the convergence study",
              "60.6 Hz: the network once per PhysX step at its default 1/60 s (0.0165 s, the "
              "nearest whole number of the 0.5 ms physics steps)", True, 10),
    Variation("logistic-hidden", {"network.hidden_activation": "logistic"},
              "hidden units' activation", "tanh (in [-1, 1], zero at zero)",
              "logistic: the outputs' sigmoid in every unit, the classic three-layer "
              "network's", True, 10),
    Variation("uniform-mutation", {"ga.mutation": "uniform"}, "GA mutation operator",
              "gaussian, sigma 0.3 (a local step)",
              "uniform: a mutated gene drawn afresh from the initial distribution, the classic "
              "GA's operator", True, 10),
    Variation("roulette", {"ga.selection": "roulette"}, "GA parent selection",
              "tournament of 3 (depends on the fitness's order only)",
              "roulette: fitness-proportional (less the worst finite fitness), the simple GA's "
              "selection", True, 10),
    Variation("elites1", {"ga.elites": 1}, "number of elites (\"elitist\")",
              "2 of 50: the best and the runner-up",
              "1: the best alone, the least that \"elitist\" needs", True, 10),
    Variation("tournament2", {"ga.tournament_size": 2}, "GA tournament size",
              "3 (moderate pressure: the best is a parent ~3x as often as the average)",
              "2: the binary tournament, the commonest (Goldberg & Deb 1991), gentler pressure",
              True, 10),
    Variation("sigma01", {"ga.mutation_sigma": 0.1}, "GA mutation step (gaussian sigma)",
              "0.3: a third of a weight's initial spread, N(0, 1)",
              "0.1: a finer step (a tenth of that spread), the mutation's other local reading",
              True, 10),
    Variation("held-twist", {"model.twist_law": "held"}, "the twist law",
              "rowing: tau the upstroke's feathering angle (flat down, feathered up)",
              "held: tau the wing's angle about its span axis, held through the stroke (the "
              "seed's words for the output, read literally; the network times any feathering)",
              True, 10),
    Variation("wide-amplitude", {"model.amplitude_range": [0.0, 1.5708]},
              "the command ranges (the seed gives none)",
              "0-40 Hz, 0-1.2 rad of flap (+-69 deg), +-1.5 rad of twist (+-86 deg)",
              "the flap's whole quarter turn: 0-1.5708 rad (+-90 deg, a wing swept from "
              "straight up to straight down), the other ranges kept (the twist's is within 4.1 "
              "deg of a quarter turn already)", True, 10),
    Variation("clipped-outputs", {"network.output_activation": "clipped"},
              "the output activation", "logistic, mapped linearly onto each command's range",
              "clipped: linear output units (the sigmoid's slope at zero) clipped to the range, "
              "as a servo clamps a linear command", True, 10),
)


@dataclasses.dataclass(frozen=True)
class WindTraining:
    """Experiment 5 re-run: paper-12 trained in a wind of ``winds()`` and tested in it."""

    key: str  # run names: parity-KEY-seedS
    wind: str  # the wind's label in ``winds()``: the test's, and the training's
    overrides: dict  # the training's config keys, the rest paper-12's
    seeds: int  # training seeds 0 .. seeds-1 (as Variation.seeds)


WIND_TRAININGS = (
    WindTraining("steady-wind", "steady", {"wind.steady": list(WIND)}, 3),  # the seed's §6
    WindTraining("turbulent-wind", "steady + turbulence wind",
                 {"wind.steady": list(WIND), "wind.turbulence": "wind"}, 3),
)

# The order the studies train in after the baseline: the seed's wind first (the issue names it),
# then the open choices, C_D first (every force of Eq. 1 scales with it), the wind's turbulent
# variant before the GA's operators and the model's and network's other choices (the plan's
# last, in the order they were added and trained).
_LAST = ("roulette", "elites1", "tournament2", "sigma01", "held-twist", "wide-amplitude",
         "clipped-outputs")
STUDIES = (WIND_TRAININGS[0], *(v for v in VARIATIONS if v.key not in _LAST), WIND_TRAININGS[1],
           *(v for v in VARIATIONS if v.key in _LAST))

# The open choices this plan does not vary (named in the report), each with what it would take.
NOT_VARIED = (
    "the parent selection read as truncation (seed §4.1's 進化戦略をエリート選択, \"evolution "
    "strategy: elite selection\", may mean the elites as the only parents; it needs a selection "
    "operator and a number of parents the seed does not give)",
)


def baseline_name(seed: int) -> str:
    return f"paper-12-seed{seed}"


def variation_name(v, seed: int) -> str:
    """A study's run: a Variation's or a WindTraining's."""
    return f"parity-{v.key}-seed{seed}"


def plan(baseline_seeds: int = BASELINE_SEEDS, variation_seeds: int | None = None):
    """The trainings in the order they run: [(name, seed, overrides, study or None)]: the
    baseline seeds, then each study's seeds (a Variation or WindTraining: ``seeds``, at most
    ``variation_seeds``: quick), in ``STUDIES`` order."""
    items = [(baseline_name(s), s, {}, None) for s in range(baseline_seeds)]
    for v in STUDIES:
        n = v.seeds if variation_seeds is None else min(v.seeds, variation_seeds)
        items += [(variation_name(v, s), s, dict(v.overrides), v) for s in range(n)]
    return items


def train_all(rep, items) -> dict[str, Path]:
    """Train (or reuse, or resume) every run of ``items`` with ``rep``'s budget; name -> run."""
    runs = {}
    for name, seed, overrides, _ in items:
        config = rep.config("paper-12", seed, "g120", **overrides)
        runs[name] = rep.trained(name, config)
    return runs


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def cached_test(rep, controller: Path, name: str, seed: int, wind=None):
    """``rep.test``, reused from ``flights/NAME.json`` when the controller and the test match."""
    spec = {"controller_sha256": _digest(controller), "seconds": rep.budget.test_seconds,
            "test_seed": 1000 + seed, "frame_dt": rep.budget.frame_dt,
            "wind": None if wind is None else dataclasses.asdict(wind)}
    spec = json.loads(json.dumps(spec))  # as stored (tuples become lists)
    cache = rep.out / "flights" / f"{name}.json"
    traj = rep.out / "flights" / f"{name}.npz"
    if cache.exists() and traj.exists():
        stored = json.loads(cache.read_text())
        if stored.get("test") == spec:
            return Flight(**{**stored["flight"], "trajectory": traj})
    flight = rep.test(controller, name, seed, wind=wind)
    write_text(cache, json.dumps({"test": spec, "flight": {
        k: v for k, v in dataclasses.asdict(flight).items() if k != "trajectory"}}, indent=1))
    return flight


def winds():
    """Experiment 5's test winds: steady (the seed's), steady with its own turbulence."""
    from tombo.wind import WindConfig

    return {"steady": WindConfig(steady=WIND),
            "steady + turbulence wind": WindConfig(steady=WIND, turbulence="wind")}


@dataclasses.dataclass
class ParityResults:
    """What ``run`` measured: (training seed, test flight) pairs by group."""

    baseline: list  # [(seed, Flight)]: paper-12 at 120 generations, still air
    variations: dict  # Variation.key -> [(seed, Flight)]
    wind: dict  # test wind label (``winds``) -> [(seed, Flight)]: the baseline controllers
    fitness: dict  # run name -> best training fitness (the last generation's best)
    test_seconds: float
    generations: int  # of every training run
    wall_s: float = 0.0
    # WindTraining.wind -> [(seed, Flight)]: trained in that wind, tested in it
    wind_trained: dict = dataclasses.field(default_factory=dict)
    walls: dict = dataclasses.field(default_factory=dict)  # run name -> training wall [s]

    def airtimes(self, pairs) -> np.ndarray:
        return np.array([f.airtime_s for _, f in pairs], float)


def run(rep, baseline_seeds: int = BASELINE_SEEDS,
        variation_seeds: int | None = None, upto: int | None = None) -> ParityResults:
    """Train what is missing, fly every test (cached); the results for ``parity_text``."""
    from tombo import runs as tombo_runs

    if rep.quick:
        baseline_seeds, variation_seeds = 2, 1
    items = plan(baseline_seeds, variation_seeds)
    if upto is not None:  # the first ``upto`` study runs only (STUDIES order; a budget cut short)
        items = items[:baseline_seeds + upto]
    trained = train_all(rep, items)
    baseline, variations = [], {v.key: [] for v in VARIATIONS}
    wind_trained = {w.wind: [] for w in WIND_TRAININGS}
    fitness, walls = {}, {}
    tests = winds()
    for name, seed, _, v in items:
        run_dir = trained[name]
        metrics = tombo_runs.read_metrics(run_dir)
        fitness[name] = float(metrics["best"][-1])
        walls[name] = float(metrics["wall_s"][-1])  # the run's wall time at its last generation
        if isinstance(v, WindTraining):
            wind_trained[v.wind].append((seed, cached_test(
                rep, run_dir / "best.npz", f"parity-{name}", seed, wind=tests[v.wind])))
            continue
        flight = cached_test(rep, run_dir / "best.npz", f"parity-{name}", seed)
        (baseline if v is None else variations[v.key]).append((seed, flight))
    wind = {}
    for label, w in tests.items():
        slug = "".join(c if c.isalnum() else "-" for c in label)
        wind[label] = [(seed, cached_test(rep, trained[baseline_name(seed)] / "best.npz",
                                          f"parity-wind-{slug}-seed{seed}", seed, wind=w))
                       for seed in range(baseline_seeds)]
    return ParityResults(baseline, variations, wind, fitness, rep.budget.test_seconds,
                         rep.config("paper-12", 0, "g120")["generations"],
                         wind_trained={k: v for k, v in wind_trained.items() if v}, walls=walls)


def summary(r: ParityResults) -> dict:
    """results.json's ``parity``: every flight's figures, by group and training seed."""
    def rows(pairs):
        return [{"seed": s, **{k: v for k, v in dataclasses.asdict(f).items()
                               if k != "trajectory"}} for s, f in pairs]

    return {"baseline": rows(r.baseline),
            "variations": {k: rows(v) for k, v in r.variations.items()},
            "wind": {k: rows(v) for k, v in r.wind.items()},
            "wind_trained": {k: rows(v) for k, v in r.wind_trained.items()},
            "best_fitness": r.fitness, "training_wall_s": r.walls, "test_seconds": r.test_seconds,
            "generations": r.generations}


def reach(value: float, airtimes) -> tuple[int, int]:
    """How many of ``airtimes`` are at least ``value``, and how many there are."""
    a = np.asarray(airtimes, float)
    return int(np.sum(a >= value)), len(a)


def upper_bound(k: int, n: int, confidence: float = 0.95) -> float:
    """Clopper-Pearson one-sided upper bound on a probability seen k times in n trials."""
    if k >= n:
        return 1.0
    lo, hi = k / n, 1.0  # the binomial tail P(X <= k | p) falls with p: bisect for 1 - conf
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        tail = sum(math.comb(n, i) * mid ** i * (1 - mid) ** (n - i) for i in range(k + 1))
        lo, hi = (mid, hi) if tail > 1 - confidence else (lo, mid)
    return hi


def rank_sum_p(a, b) -> float:
    """Exact two-sided permutation p-value of the rank sum of ``a`` among ``a`` + ``b``
    (Wilcoxon-Mann-Whitney; ties get mid ranks): every split of the pooled values enumerated."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    pooled = np.concatenate([a, b])
    order = pooled.argsort(kind="stable")
    ranks = np.empty(len(pooled))
    ranks[order] = np.arange(1, len(pooled) + 1)
    for v in np.unique(pooled):  # mid ranks for ties
        ranks[pooled == v] = ranks[pooled == v].mean()
    mean = len(a) * (len(pooled) + 1) / 2
    seen = abs(ranks[:len(a)].sum() - mean)
    sums = [abs(ranks[list(c)].sum() - mean)
            for c in itertools.combinations(range(len(pooled)), len(a))]
    return float(np.mean(np.asarray(sums) >= seen - 1e-9))


def holm(ps, alpha: float = 0.05) -> list[bool]:
    """Holm's step-down test (Holm 1979, Scand. J. Statist. 6:65): which of the p-values ``ps``
    reject at a family-wise error rate ``alpha``: the i-th smallest (from 0) against
    alpha / (m - i), stopping at the first that does not (strictly below, as the report's
    ``p < SIGNIFICANCE``; Holm writes <=, which only an exact tie tells apart)."""
    ps = np.asarray(ps, float)
    if np.isnan(ps).any():
        raise ValueError(f"holm: a p-value is NaN: {ps.tolist()}")
    reject = [False] * len(ps)
    for i, j in enumerate(np.argsort(ps, kind="stable")):
        if ps[j] >= alpha / (len(ps) - i):
            break
        reject[j] = True
    return reject


def figures(r: ParityResults, folder: Path) -> dict[str, Path]:
    """The airtime of every flight of 3b and 5b, the paper's ~90 s marked."""
    from tombo import figures as f

    groups = {f"paper-12 ({len(r.baseline)} seeds)": list(r.airtimes(r.baseline))}
    for v in VARIATIONS:
        if r.variations.get(v.key):
            groups[v.label] = list(r.airtimes(r.variations[v.key]))
    for label, pairs in r.wind.items():
        groups[f"paper-12, wind: {label}"] = list(r.airtimes(pairs))
    for label, pairs in r.wind_trained.items():
        groups[f"paper-12 trained in wind: {label}"] = list(r.airtimes(pairs))
    return {"parity_airtime": f.airtime_distributions(
        groups, folder / "parity_airtime.png", r.test_seconds,
        marks={f"seed (paper): ~{PAPER_AIRTIME_S:g} s": PAPER_AIRTIME_S})}
