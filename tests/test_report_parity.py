"""The parity study (tombo_experiments.parity, report sections 3b and 5b): its statistics against
closed forms and an independent recursion, its plan, its cached tests, its Markdown from a fixture
(every number of the fixture reaches the report, every table is whole), and its splice into a
stored report (3b after section 3, 5b after section 5, section 3's verdict replaced)."""

import dataclasses
import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from tombo_experiments import parity, parity_text
from tombo_experiments.reproduce import QUICK, Flight, summary_json
from tombo_experiments.splice import splice


def test_upper_bound_is_clopper_pearson():
    for n in (1, 3, 10, 40):  # k = 0: the closed form 1 - alpha^(1/n)
        assert parity.upper_bound(0, n) == pytest.approx(1 - 0.05 ** (1 / n), abs=1e-12)
    for k, n in ((1, 10), (3, 10), (7, 20)):  # the bound is where the tail P(X <= k) is 5 %
        p = parity.upper_bound(k, n)
        tail = sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k + 1))
        assert tail == pytest.approx(0.05, abs=1e-9) and k / n < p < 1
    assert parity.upper_bound(1, 10) == pytest.approx(0.3942, abs=1e-4)  # published tables
    assert parity.upper_bound(10, 10) == 1.0


@functools.cache
def _u_count(n1: int, n2: int, u: int) -> int:
    """Orderings of n1 + n2 distinct values with Mann-Whitney U = u (Mann & Whitney 1947's
    recursion: the largest value belongs to the first sample or the second)."""
    if u < 0:
        return 0
    if n1 == 0 or n2 == 0:
        return int(u == 0)
    return _u_count(n1 - 1, n2, u - n2) + _u_count(n1, n2 - 1, u)


@pytest.mark.parametrize("seed", range(6))
def test_rank_sum_p_matches_the_mann_whitney_recursion(seed):
    rng = np.random.default_rng(seed)
    n1, n2 = (3, 10) if seed % 2 else (5, 7)
    a, b = rng.normal(seed * 0.4, 1, n1), rng.normal(0, 1, n2)
    u = sum(int(x > y) for x in a for y in b)
    total = math.comb(n1 + n2, n1)
    extreme = abs(u - n1 * n2 / 2)
    p = sum(_u_count(n1, n2, v) for v in range(n1 * n2 + 1)
            if abs(v - n1 * n2 / 2) >= extreme - 1e-9) / total
    assert parity.rank_sum_p(a, b) == pytest.approx(p, abs=1e-12)


def test_rank_sum_p_extremes_and_ties():
    assert parity.rank_sum_p([1, 2, 3], range(4, 14)) == pytest.approx(2 / 286)
    assert parity.rank_sum_p([20, 21, 22], range(4, 14)) == pytest.approx(2 / 286)
    assert parity.rank_sum_p([2.0] * 3, [2.0] * 10) == 1.0  # all tied: no evidence


def test_plan_trains_the_baseline_then_each_study_its_seeds():
    items = parity.plan()
    names = [name for name, *_ in items]
    assert names[:10] == [f"paper-12-seed{s}" for s in range(10)]  # experiment 3's run names
    assert len(names) == len(set(names)) == 10 + sum(v.seeds for v in parity.STUDIES)
    assert sorted(v.key for v in parity.STUDIES) == sorted(
        v.key for v in parity.VARIATIONS + parity.WIND_TRAININGS)
    expected = [(v.key, s) for v in parity.STUDIES for s in range(v.seeds)]
    assert [(v.key, seed) for _, seed, _, v in items[10:]] == expected
    assert items[10][3] == parity.WIND_TRAININGS[0]  # the seed's steady wind first
    for name, seed, overrides, v in items[10:]:
        assert name == f"parity-{v.key}-seed{seed}" and overrides == v.overrides
        if isinstance(v, parity.Variation):
            assert len(overrides) == 1  # each varied alone
    planned = [v for v in parity.STUDIES if v.seeds]  # quick: one seed of each planned
    assert len(parity.plan(2, 1)) == 2 + len(planned) and planned


def test_every_variation_is_a_valid_config_that_differs_from_paper12_in_one_key():
    from tombo import config as cfg

    base = cfg.load(preset="paper-12")
    for v in parity.VARIATIONS:
        varied = cfg.load(preset="paper-12", overrides=v.overrides)
        (key, value), = v.overrides.items()
        section, name = key.split(".")
        assert varied[section][name] == value != base[section][name]
        assert cfg.identity({**varied, section: base[section]}) == cfg.identity(base)


def test_each_wind_training_trains_in_its_test_wind_and_differs_only_in_the_wind():
    from tombo import config as cfg

    base = cfg.load(preset="paper-12")
    tests = parity.winds()
    assert [w.wind for w in parity.WIND_TRAININGS] == list(tests)
    for w in parity.WIND_TRAININGS:
        trained = cfg.load(preset="paper-12", overrides=w.overrides)
        assert cfg.identity({**trained, "wind": base["wind"]}) == cfg.identity(base)
        assert cfg.wind_config(trained) == tests[w.wind]  # the training's wind is the test's
    assert tests["steady"].turbulence == "none" and tuple(tests["steady"].steady) == parity.WIND


class _Rep:
    """What cached_test needs of a Reproduction: out, budget, and a test that counts flights."""

    def __init__(self, out: Path):
        self.out, self.budget, self.flown = out, QUICK, 0

    def test(self, controller, name, seed, wind=None):
        self.flown += 1
        path = self.out / "flights" / f"{name}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"trajectory")
        return Flight(1.5 + seed, 0.25, 0.5, 0.125, 0, path)


def test_cached_test_flies_once_per_controller_and_test(tmp_path):
    rep, controller = _Rep(tmp_path), tmp_path / "best.npz"
    controller.write_bytes(b"genome 1")
    first = parity.cached_test(rep, controller, "f", 0)
    again = parity.cached_test(rep, controller, "f", 0)
    assert rep.flown == 1 and again == first
    parity.cached_test(rep, controller, "f", 0, wind=parity.winds()["steady"])  # another test
    parity.cached_test(rep, controller, "f", 0, wind=parity.winds()["steady"])  # reused
    assert rep.flown == 2
    controller.write_bytes(b"genome 2")  # another controller
    parity.cached_test(rep, controller, "f", 0, wind=parity.winds()["steady"])
    assert rep.flown == 3


def _fixture(tmp_path, n=10, m=3) -> parity.ParityResults:
    rng = np.random.default_rng(3)

    def flights(k, low, high):  # distinct airtimes with one decimal, so each prints as itself
        times = rng.choice(np.arange(low * 10, high * 10), k, replace=False) / 10
        return [(s, Flight(float(t), round(float(rng.uniform(0.5, 4)), 2),
                           round(float(rng.uniform(0.3, 0.9)), 2),
                           round(float(rng.uniform(1, 5)), 2), 0, tmp_path / f"{s}.npz"))
                for s, t in enumerate(times)]

    baseline = flights(n, 20, 95)
    return parity.ParityResults(
        baseline, {v.key: flights(m, 10, 110) for v in parity.VARIATIONS},
        {label: flights(n, 1, 120) for label in parity.winds()},
        {f"paper-12-seed{s}": 113000.0 + 17 * s for s in range(n)}, 120.0, 120, 600.0,
        {label: flights(5, 1, 120) for label in parity.winds()},
        {**{f"paper-12-seed{s}": 240.0 + 10 * s for s in range(n)}, "parity-cd2-seed0": 500.0})


def _tables_whole(lines):
    table = [line for line in lines if line.startswith("|")]
    widths = {}
    for line in table:
        widths.setdefault(line.count(" | "), []).append(line)
    for line in lines:
        if line.startswith("| ---"):
            assert line.count(" | ") in widths
    return table


def test_sections_carry_every_number_of_the_fixture(tmp_path):
    r = _fixture(tmp_path)
    figs = {"parity_airtime": tmp_path / "figures" / "parity_airtime.png"}
    text = "\n".join(parity_text.section_3b(r, tmp_path, figs)
                     + parity_text.section_5b(r, tmp_path, figs))
    base = r.airtimes(r.baseline)
    for seed, f in r.baseline:
        assert f"| {seed} | {r.fitness[f'paper-12-seed{seed}']:,.2f} | {f.airtime_s:.2f} |" in text
    assert f"median **{np.median(base):.1f} s**" in text
    k = int(np.sum(base >= 90))
    assert f"**{k} of 10**" in text and f"at most {parity.upper_bound(k, 10):.0%}" in text
    for v in parity.VARIATIONS:
        a = r.airtimes(r.variations[v.key])
        assert ", ".join(f"{x:.1f}" for x in a) in text and v.reading in text
        assert f"| {parity_text.p_text(parity.rank_sum_p(a, base))} |" in text
    for label, pairs in r.wind.items():
        a = r.airtimes(pairs)
        assert f"{np.median(a):.1f} [{a.min():.1f} - {a.max():.1f}]" in text and label in text
        trained = r.airtimes(r.wind_trained[label])
        assert ", ".join(f"{s}: {f.airtime_s:.1f}" for s, f in r.wind_trained[label]) in text
        assert (f"median {np.median(trained):.1f} s against {np.median(a):.1f} s, rank-sum p = "
                f"{parity_text.p_text(parity.rank_sum_p(trained, a))}") in text
    assert text.count(parity_text.SEED_WIND) == 1  # on the row trained in the steady wind
    row = next(line for line in text.split("\n") if parity_text.SEED_WIND in line)
    assert row.startswith("| steady (2 m/s along x) | steady (2 m/s along x) |")
    for choice in parity.NOT_VARIED:
        assert choice in text
    assert "figures/parity_airtime.png" in text
    assert ("`paper-12` median 285 s [240 - 330] over 10 runs; the variations and wind "
            "trainings median 500 s [500 - 500] over 1 run; 0.9 h of training in all.") in text
    assert not re.search(r"\{[a-z_]+[:}]", text)  # no template left unformatted
    _tables_whole(text.split("\n"))
    verdict = parity_text.verdict_3(r)
    assert f"{k} of 10" in verdict and verdict.startswith("misses" if 2 * k < 10 else "matches")


def test_p_text_keeps_small_p_values_readable():
    assert parity_text.p_text(0.0312) == "0.031" and parity_text.p_text(1.0) == "1.00"
    assert parity_text.p_text(0.0496) == "0.0496"  # below 0.05: never printed as 0.05
    assert parity_text.p_text(2 / math.comb(15, 5)) == "0.00067"  # 5 seeds against 10


def test_section_5b_without_wind_trainings_quotes_the_seed_on_the_still_trained_row(tmp_path):
    r = _fixture(tmp_path)
    r.wind_trained = {}
    lines = parity_text.section_5b(r, tmp_path, {})
    text = "\n".join(lines)
    row = next(line for line in lines if parity_text.SEED_WIND in line)
    assert row.startswith("| steady (2 m/s along x) | still air (section 3b) |")
    assert text.count(parity_text.SEED_WIND) == 1 and "trained for" not in text
    assert "Not trained in this run: steady, steady + turbulence wind" in text


class _StudyRep(_Rep):
    """A Reproduction for ``parity.run``: trained runs are folders with a metrics.csv, and each
    test records its controller's run and its wind."""

    quick = False

    def __init__(self, out: Path):
        super().__init__(out)
        self.tests = {}

    def config(self, preset, seed, role, **overrides):
        return {"generations": 120, "overrides": overrides}

    def trained(self, name, config):
        run = self.out / "runs" / name
        run.mkdir(parents=True, exist_ok=True)
        (run / "best.npz").write_bytes(name.encode())
        (run / "metrics.csv").write_text("generation,best,mean,std,best_airtime_s,"
                                         "mean_airtime_s,failed,wall_s\n1,7.5,1,1,1,1,0,250\n")
        return run

    def test(self, controller, name, seed, wind=None):
        self.tests[name] = (Path(controller).parent.name, wind)
        return super().test(controller, name, seed, wind)


def test_run_flies_each_wind_training_in_its_own_wind_and_the_variations_in_still_air(tmp_path):
    rep = _StudyRep(tmp_path)
    r = parity.run(rep, baseline_seeds=2, variation_seeds=2)
    tests = parity.winds()
    for w in parity.WIND_TRAININGS:
        for seed in range(min(w.seeds, 2)):
            assert rep.tests[f"parity-parity-{w.key}-seed{seed}"] == (
                f"parity-{w.key}-seed{seed}", tests[w.wind])
        assert [s for s, _ in r.wind_trained.get(w.wind, [])] == list(range(min(w.seeds, 2)))
    assert parity.WIND_TRAININGS[0].wind in r.wind_trained  # the seed's steady wind is planned
    for v in parity.VARIATIONS:
        for seed in range(min(v.seeds, 2)):
            assert rep.tests[f"parity-parity-{v.key}-seed{seed}"] == (
                f"parity-{v.key}-seed{seed}", None)
        assert [s for s, _ in r.variations[v.key]] == list(range(min(v.seeds, 2)))
    assert set(r.variations) == {v.key for v in parity.VARIATIONS}  # no wind among them
    for label, w in tests.items():  # the still-air controllers in both winds
        assert [s for s, _ in r.wind[label]] == [0, 1]
        slug = "".join(c if c.isalnum() else "-" for c in label)
        assert rep.tests[f"parity-wind-{slug}-seed1"] == ("paper-12-seed1", w)
    assert r.walls["paper-12-seed0"] == 250.0 and r.fitness["parity-cd2-seed1"] == 7.5
    assert len(rep.tests) == len(parity.plan(2, 2)) + 2 * len(tests)


def test_splice_puts_3b_after_section_3_and_5b_after_section_5(tmp_path):
    r = _fixture(tmp_path)
    stored, run = tmp_path / "stored", tmp_path / "run"
    row = ("| airtime at 120 generations [s] | 46.83 [32.29 - 64.28] | \"about 90 seconds\" | "
           "misses the seed's ~90 s |")
    lines = ["# Report", "", "Generated by `tombo reproduce --out X` on then.", "",
             "## 3. Twelve outputs - 788 s", "", "| a | b | c | d |", row, "",
             "## 4. Longer training episodes - 1 s", "", "## 5. Wind (seed §6) - 717 s", "",
             "text 5", "", "## 6. The seed's GA - 8 s", "", "## Rerun", "",
             "    tombo reproduce --out X", ""]
    for folder in (stored, run):
        (folder / "figures").mkdir(parents=True)
    (stored / "REPORT.md").write_text("\n".join(lines))
    (stored / "results.json").write_text(json.dumps({"twelve": 1, "wall_s": {"total": 9}}))
    body = (["# Parity", "", "Generated by `tombo reproduce --only parity` on now.", ""]
            + parity_text.section_3b(r, run, {"parity_airtime": run / "figures" / "p.png"})
            + parity_text.section_5b(r, run, {}) + ["## Rerun", ""])
    (run / "REPORT.md").write_text("\n".join(body))
    (run / "figures" / "p.png").write_bytes(b"png")
    (run / "results.json").write_text(json.dumps(summary_json({"parity": r}, {"parity": 5.0})))
    splice(run, stored, "parity")
    text = (stored / "REPORT.md").read_text().split("\n")
    heads = [line.split(" - ")[0] for line in text if line.startswith("## ")]
    assert heads == ["## 3. Twelve outputs", f"## 3b. {parity_text.TITLE_3B}",
                     "## 4. Longer training episodes", "## 5. Wind (seed §6)",
                     f"## 5b. {parity_text.TITLE_5B}", "## 6. The seed's GA", "## Rerun"]
    verdict = next(line for line in text if line.startswith("| airtime at 120 generations"))
    assert verdict.endswith(f"| {parity_text.verdict_3(r)} |")
    assert verdict.count(" | ") == row.count(" | ")
    assert "text 5" in text and (stored / "figures" / "p.png").read_bytes() == b"png"
    assert "    tombo reproduce --only parity --out DIR   # sections 3b and 5b alone" in text
    once = (stored / "REPORT.md").read_text()
    splice(run, stored, "parity")  # again: replaced, not added
    assert (stored / "REPORT.md").read_text() == once
    results = json.loads((stored / "results.json").read_text())
    assert results["twelve"] == 1 and results["parity"]["section3_verdict"] == verdict.split(
        " | ")[-1][:-2]


def test_holm_steps_down_and_stops_at_the_first_kept_hypothesis():
    # Holm (1979): m = 4 sorted p against 0.05/4, 0.05/3, 0.05/2, 0.05/1
    assert parity.holm([0.01, 0.04, 0.03, 0.005]) == [True, False, False, True]
    # 0.012 < 0.0125 and 0.0166 < 0.01667, then 0.02 < 0.025 and 0.04 < 0.05: all rejected
    assert parity.holm([0.04, 0.012, 0.02, 0.0166]) == [True] * 4
    # the step-down stops: the second smallest, 0.04 (below 0.05 alone), fails 0.05 / 2
    assert parity.holm([0.001, 0.3, 0.04]) == [True, False, False]
    assert parity.holm([0.007] * 13) == [False] * 13  # 3 seeds each: 0.007 > 0.05 / 13


def test_the_family_of_readings_is_corrected_by_holm(tmp_path):
    r = _fixture(tmp_path)
    tiny = [(s, dataclasses.replace(f, airtime_s=1.0 + s)) for s, f in r.baseline[:5]]
    r.variations = {k: r.baseline[:3] for k in r.variations}  # the baseline's own: no shift
    r.variations["control60"] = tiny  # 5 seeds below all 10: p = 2 / C(15, 5) = 0.0007
    r.variations["cd2"] = tiny[:3]  # 3 seeds below all 10: p = 0.007, shown alone only
    text = parity_text.family_text(parity.VARIATIONS, parity_text.p_values(
        r, parity.VARIATIONS, r.airtimes(r.baseline)))
    m = len(parity.VARIATIONS)
    assert f"the {m} readings are {m} tests" in text
    assert f"below {parity_text.p_text(0.05 / m)}" in text
    assert "shifts shown alone (`cd2`, `control60`), `control60` survives it." in text
    r.variations["control60"] = r.baseline[:3]
    r.variations["cd2"] = r.baseline[:3]
    text = parity_text.family_text(parity.VARIATIONS, parity_text.p_values(
        r, parity.VARIATIONS, r.airtimes(r.baseline)))
    assert text.endswith("No reading shows a shift even alone.")


def test_the_longest_flight_names_every_reading_that_flew_it(tmp_path):
    r = _fixture(tmp_path)
    whole = [(s, dataclasses.replace(f, airtime_s=120.0)) for s, f in r.baseline[:3]]
    r.variations = {k: r.baseline[:3] for k in r.variations}
    a, b = parity.VARIATIONS[0], parity.VARIATIONS[-1]
    r.variations[a.key], r.variations[b.key] = whole, whole[:1] + r.baseline[1:3]
    text = "\n".join(parity_text.section_3b(r, tmp_path, {}))
    assert (f"Longest test flight of any reading: 120.0 s, the whole test, with `{a.label}`, "
            f"`{b.label}`; it reaches the paper's ~90 s.") in text


def test_a_default_gives_way_only_to_a_faithful_longer_reading_that_survives_holm(tmp_path):
    r = _fixture(tmp_path)
    base = r.airtimes(r.baseline)
    long = [(s, dataclasses.replace(f, airtime_s=100.0 + s)) for s, f in r.baseline]
    r.variations = {k: r.baseline[:3] for k in r.variations}
    faithful = next(v for v in parity.VARIATIONS if v.as_faithful)

    def kept():
        ps = parity_text.p_values(r, parity.VARIATIONS, base)
        return parity_text._kept(r, parity.VARIATIONS, base, ps)

    r.variations[faithful.key] = long[:3]  # p = 0.007 alone: does not survive 11 tests
    assert kept().startswith("No reading is both at least as faithful")
    r.variations[faithful.key] = long  # 10 seeds above all 10: p = 2 / C(20, 10)
    assert kept().startswith(f"At least as faithful to the text and longer: {faithful.reading};")
    unfaithful = next(v for v in parity.VARIATIONS if not v.as_faithful)
    r.variations[faithful.key], r.variations[unfaithful.key] = r.baseline[:3], long
    assert kept().startswith("No reading")
