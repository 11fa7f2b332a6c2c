"""Which of a training's validated controllers hold the 3 m/s wind test, and which one each
validation rule keeps (``episode.validation_wind``: "draws" or "top").

    python bench/validation_pick.py RUN [RUN ...] [--seconds 300] [--test-seed 7000] \
        [--json out.json]

For each run (``episode.keep = "validated"``, every checkpoint kept, as ``tombo train`` keeps
them): CMA-ES's mean at every validated generation, read back from that generation's
checkpoint; each mean scored by the validation flights of both rules
(``tombo.validation.Validator``: the run's own rule must give its ``validation.csv`` scores
again, which the script checks); and each mean flown in report section 9's wind test (3 m/s
towards -x with its own turbulence, a 3 m/s 1 - cosine gust across it at 150 s; random drag)
with one test seed per run, ``--test-seed`` + training seed, which section 9 (4000-4204) does
not use. The same test flight for every mean of a run, so they compare.

What it shows: how many of a run's means hold the test (up the whole flight within 0.3 m RMS:
the most any rule that picks among them could reach), and what each rule keeps. The test
seeds here are not section 9's, so a rule chosen on them is still tested fresh there.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import numpy as np

from tombo import config as cfg
from tombo import runs, sim, validation, wings
from tombo.controllers.ann import MLP
from tombo.io import write_text
from tombo.model import build_model, build_model_and_xml
from tombo.tasks.base import flight_metrics
from tombo_experiments.dragonfly import TARGET_WIND_RMSE_M, test_winds

RULES = ("draws", "top")
WIND_TEST = "wind 3 m/s, its own turbulence"


def means(run: Path, config: dict, size: int, generations: np.ndarray) -> np.ndarray:
    """CMA-ES's mean after each of the validated ``generations`` (from the checkpoints)."""
    opt = cfg.optimizer(config, size)
    return np.stack([opt.center(runs.optimizer_state(opt, runs.load_checked(
        runs.checkpoint_path(run, int(g)), "checkpoint"))) for g in generations])


def scores(config: dict, model, genomes: np.ndarray, generations: np.ndarray,
           rule: str) -> np.ndarray:
    c = copy.deepcopy(config)
    c["episode"]["validation_wind"] = rule
    v = validation.Validator(c, model)
    try:
        return np.array([v.score(g, int(n)).score for g, n in zip(genomes, generations,
                                                                    strict=True)])
    finally:
        v.close()


def test_flights(config: dict, genomes: np.ndarray, test_seed: int, seconds: float,
                 threads: int | None) -> dict[str, np.ndarray]:
    """Every mean in the wind test, one batch, all with the same test seed."""
    c = copy.deepcopy(config)
    c["air"]["mode"] = "random"  # the tests' drag
    model, xml = build_model_and_xml(cfg.model_config(c))
    net = MLP.from_genomes(genomes, cfg.network_spec(c), wings.command_ranges(model))
    ev = sim.Evaluator(model, len(genomes), threads=threads,
                       control_dt=c["episode"]["control_dt"], model_xml=xml)
    target = cfg.task(c).target
    seeds = np.repeat(sim.individual_seeds(test_seed, 1), len(genomes))
    r = ev.run(net, seconds, seeds=seeds, wind=test_winds(seconds)[WIND_TEST],
               stop_on_touch=True, target=target)
    m = flight_metrics(r, target[2], target[:2])
    return {"airtime_s": np.asarray(r.airtime, float),
            "altitude_rmse_m": np.asarray(m["altitude_rmse_m"], float)}


def study(run: Path, seconds: float, test_seed: int, threads: int | None) -> dict:
    config = cfg.loads((run / "config.toml").read_text())
    model = build_model(cfg.model_config(config))
    size = cfg.network_spec(config).size
    rows = runs.read_validation(run)
    generations = rows["generation"].astype(int)
    genomes = means(run, config, size, generations)
    by_rule = {rule: scores(config, model, genomes, generations, rule) for rule in RULES}
    own = config["episode"]["validation_wind"]
    if not np.array_equal(by_rule[own], rows["score"]):
        raise SystemExit(f"{run}: the validation scores differ from its validation.csv")
    seed = test_seed + int(config["seed"])
    flights = test_flights(config, genomes, seed, seconds, threads)
    holds = (flights["airtime_s"] >= seconds - 1e-6) & \
        (flights["altitude_rmse_m"] <= TARGET_WIND_RMSE_M)
    kept = {rule: int(generations[int(np.argmax(s))]) for rule, s in by_rule.items()}
    return {"run": str(run), "training_seed": int(config["seed"]), "test_seed": seed,
            "seconds": seconds, "generations": generations.tolist(),
            "scores": {k: v.tolist() for k, v in by_rule.items()},
            "airtime_s": flights["airtime_s"].tolist(),
            "altitude_rmse_m": flights["altitude_rmse_m"].tolist(),
            "holds": holds.tolist(), "kept": kept,
            "kept_holds": {rule: bool(holds[list(generations).index(g)])
                           for rule, g in kept.items()}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--seconds", type=float, default=300.0)
    p.add_argument("--test-seed", type=int, default=7000)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--json", type=Path, default=None)
    a = p.parse_args(argv)
    for run in a.runs:
        if not (run / "validation.csv").exists():
            p.error(f"{run}: no validation.csv (not a run with episode.keep = 'validated')")
    out = []
    for run in a.runs:
        r = study(run, a.seconds, a.test_seed, a.threads)
        out.append(r)
        n = len(r["generations"])
        print(f"{run}: {sum(r['holds'])} of {n} validated means hold the wind test "
              f"(test seed {r['test_seed']}); kept: " + ", ".join(
                  f"{rule} generation {g} ({'holds' if r['kept_holds'][rule] else 'misses'})"
                  for rule, g in r["kept"].items()), flush=True)
        if a.json:
            write_text(a.json, json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
