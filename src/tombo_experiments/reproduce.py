"""``tombo reproduce``: every experiment of the seed, re-run, and ``REPORT.md`` beside the paper.

    tombo reproduce --out repro            # the seed's budgets, 3 training seeds each
    tombo reproduce --out repro --quick    # the same pipeline with tiny budgets (a smoke test)

Experiments (seed §5 and §6; each trained with every seed of ``seeds``):

1. before learning (Fig. 2): the GA's initial population tested in random drag;
2. 6 outputs, 80 generations (Fig. 3, Table 1): curves, airtime, yaw rate;
3. 12 outputs at 80 and 120 generations (Figs. 4, 5, Table 2): curves, airtime, altitude error;
4. training episodes of 5, 10 and 20 s at an equal simulated-time budget (the seed's claim);
5. wind (§6, which exploded for the seed): trained in wind and turbulence, tested in them;
6. the seed's GA against CMA-ES at equal evaluations;
7. beyond the paper (``tombo_experiments.beyond``): the ``robust`` and ``station`` presets, 5
   training seeds each, 300 s tests in still air and in wind, and an ablation;
8. the dragonfly flyer (``tombo_experiments.flyer``): the anax flyer's physics measured, no
   training (closed-form checks, published data, strength, climb, hover power, open loop);
9. the dragonfly preset (``tombo_experiments.dragonfly``): the anax flyer trained with 5 seeds,
   300 s tests in still air and in wind, its wing motion, an ablation of the fitness terms.

3b, 5b. parity (``tombo_experiments.parity``): experiment 3 at 120 generations over 10 training
   seeds, the seed's open choices varied alone, and experiment 5 in the seed's steady wind.

``only`` (``--only``) runs some of them (keys: before, six, twelve, episodes, wind, optimizers,
parity, beyond, flyer, dragonfly); the report then has those sections.

Every number in the report is measured by this run; the seed's results are quoted from the paper
and marked as such. Runs land in ``OUT/runs/...``; a reproduce that is interrupted and started
again resumes the unfinished runs and reuses the finished ones.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tombo import config as cfg
from tombo import figures, runs, sim, wings
from tombo.controllers.ann import MLP
from tombo.io import write_text
from tombo.model import build_model_and_xml
from tombo.testflight import evaluate_controller
from tombo.train import train
from tombo.trajectory import Trajectory
from tombo_experiments import beyond, dragonfly, flyer, parity, parity_text
from tombo_experiments.flight import Flight
from tombo_experiments.text import beyond_only_markdown, report_markdown

SEEDS = (0, 1, 2)  # at least 3 training seeds per experiment (median, min, max)
TEST_SECONDS = 120.0  # the test flight in random drag; the seed's best flew about 90 s
PAPER_AIRTIME_S = 90.0  # seed §5, Fig. 5: "about 90 s" at 120 generations, 12 outputs


@dataclasses.dataclass(frozen=True)
class Budget:
    population: int | None  # None: the preset's 50
    generations: dict[str, int]  # by run role
    episode: dict[str, float]  # training episode seconds by role
    test_seconds: float
    frame_dt: float


FULL = Budget(None, {"g80": 80, "g120": 120, "e10": 60, "e20": 30},
              {"e5": 5.0, "e10": 10.0, "e20": 20.0}, TEST_SECONDS, 0.02)
# tiny budgets, the same pipeline (CI's smoke test); equal simulated time per episode length
QUICK = Budget(6, {"g80": 2, "g120": 4, "e10": 2, "e20": 1},
               {"e5": 0.25, "e10": 0.5, "e20": 1.0}, 1.0, 0.02)


def yaw_rate(traj: Trajectory, airtime: float) -> float:
    """Mean absolute rate of change of the heading (the body x axis in the horizontal plane)
    while airborne [rad/s]."""
    heading = dragonfly.headings(traj.body_quat[:, 0])
    keep = traj.time <= airtime + 1e-9
    if keep.sum() < 2:
        return 0.0
    return float(np.mean(np.abs(np.diff(heading[keep]) / np.diff(traj.time[keep]))))


class Reproduction:
    def __init__(self, out: Path, *, quick: bool, seeds=SEEDS, threads: int | None = None,
                 log: Callable[[str], None] = print, only: tuple[str, ...] | None = None):
        self.only = check_only(only)
        self.out = Path(out)
        self.quick = quick
        self.budget = QUICK if quick else FULL
        self.seeds = tuple(seeds)
        self.threads = threads
        self.log = log
        self.wall: dict[str, float] = {}

    # --- building blocks ------------------------------------------------------------------

    def config(self, preset: str, seed: int, role: str, **overrides) -> dict:
        b = self.budget
        flat = {"seed": seed, "threads": self.threads or 0,
                "generations": b.generations.get(role, b.generations["g120"]),
                "episode.seconds": b.episode.get(role, b.episode["e5"])}
        if preset == "paper-6":
            flat["generations"] = b.generations["g80"]
        if b.population is not None:
            flat["population"] = b.population
        flat.update(overrides)
        return cfg.load(preset=preset, overrides=flat)

    def trained(self, name: str, config: dict) -> Path:
        """A finished training run (trained, resumed or reused)."""
        run = self.out / "runs" / name
        if (run / "config.toml").exists():
            if cfg.identity(cfg.load(path=run / "config.toml")) != cfg.identity(config):
                raise runs.RunError(f"{run} holds a run of another config than this code's "
                                    f"{name}; remove it to train it again, or use another --out")
            done = len(runs.read_metrics(run)["generation"]) if (run / "metrics.csv").exists() \
                else 0
            if done >= config["generations"]:
                return run
            self.log(f"  resuming {name} at generation {done}")
            train(config, run, resume=True)
        else:
            self.log(f"  training {name}: {config['generations']} generations of "
                     f"{config['episode']['seconds']:g} s")
            train(config, run)
        return run

    def beyond_config(self, preset: str, seed: int, overrides: dict) -> dict:
        """A beyond-the-paper preset's config (quick: tiny budgets)."""
        flat = {"seed": seed, "threads": self.threads or 0, **overrides}
        if self.quick:
            flat = {"generations": 2, "population": 6, "episode.seconds": 0.25,
                    "episode.validation_seconds": 0.25, "episode.validation_flights": 2, **flat}
        return cfg.load(preset=preset, overrides=flat)

    def controller_at(self, run: Path, generation: int) -> Path:
        """The best controller after ``generation`` generations, from that checkpoint."""
        path = run / f"best_gen{generation}.npz"
        if path.exists():
            return path
        config = cfg.load(path=run / "config.toml")
        checkpoint = runs.load_checkpoint(runs.checkpoint_path(run, generation))
        if checkpoint.kept is not None:  # what best.npz held then (episode.keep)
            genome, fitness = checkpoint.kept
        else:
            opt = cfg.optimizer(config, cfg.network_spec(config).size)
            genome, fitness = opt.best(checkpoint.optimizer_state(opt))
        runs.save_controller(path, genome, cfg.dumps(config), fitness=fitness,
                             generation=generation)
        return path

    def test(self, controller: Path, name: str, seed: int, wind=None) -> Flight:
        """The seed's test: random drag, up to the test length, trajectory recorded."""
        traj_path = self.out / "flights" / f"{name}.npz"
        r = evaluate_controller(controller, duration=self.budget.test_seconds, drag="random",
                                seed=1000 + seed, wind=wind, threads=self.threads,
                                trajectory=str(traj_path), frame_dt=self.budget.frame_dt)
        traj = Trajectory.load(traj_path)
        return Flight(r["airtime_s"], r["altitude_rmse_m"], r["mean_up_dot"],
                      yaw_rate(traj, r["airtime_s"]), r["failed"], traj_path)

    # --- the experiments ------------------------------------------------------------------

    def before_learning(self) -> dict:
        """Seed Fig. 2: the initial population's controllers, tested in random drag."""
        flights, curves = [], []
        for seed in self.seeds:
            config = self.config("paper-12", seed, "g120", **{"air.mode": "random"})
            model, xml = build_model_and_xml(cfg.model_config(config))
            spec = cfg.network_spec(config)
            opt = cfg.optimizer(config, spec.size)
            genomes, _ = opt.ask(opt.init(seed))
            ev = sim.Evaluator(model, len(genomes), threads=self.threads or None)
            seeds = sim.individual_seeds(1000 + seed, len(genomes))
            net = MLP.from_genomes(genomes, spec, wings.command_ranges(model))
            r = ev.run(net, self.budget.test_seconds, seeds=seeds, stop_on_touch=True)
            i = int(np.argsort(r.airtime)[len(r.airtime) // 2])  # the median individual
            one = sim.Evaluator(model, 1, threads=1, model_xml=xml).run(
                MLP.from_genomes(genomes[i:i + 1], spec, wings.command_ranges(model)),
                self.budget.test_seconds, seeds=seeds[i:i + 1], stop_on_touch=True,
                record=[0], frame_dt=self.budget.frame_dt)
            path = self.out / "flights" / f"before-seed{seed}.npz"
            one.trajectories[0].save(path)
            metrics = cfg.task(config).metrics(one)
            flights.append(Flight(float(one.airtime[0]), float(metrics["altitude_rmse_m"][0]),
                                  float(metrics["mean_up_dot"][0]),
                                  yaw_rate(one.trajectories[0], float(one.airtime[0])),
                                  int(one.failed.sum()), path))
            curves.append(r.airtime)
        return {"flights": {"before learning": flights},
                "population_airtime": np.concatenate(curves)}

    def train_and_test(self, label: str, preset: str, role: str, at: tuple[int, ...] = (),
                       **overrides) -> dict:
        flights: dict[str, list[Flight]] = {}
        metrics = []
        for seed in self.seeds:
            config = self.config(preset, seed, role, **overrides)
            run = self.trained(f"{label}-seed{seed}", config)
            metrics.append(runs.read_metrics(run))
            for g in at or (config["generations"],):
                name = f"{label} @{g}" if at else label
                controller = self.controller_at(run, g)
                flights.setdefault(name, []).append(
                    self.test(controller, f"{label}-g{g}-seed{seed}", seed))
        return {"flights": flights, "metrics": metrics}

    def run(self) -> Path:
        b, t0 = self.budget, time.perf_counter()
        results: dict[str, dict] = {}
        plan = [
            ("before", "1. Before learning", self.before_learning),
            ("six", "2. 6 outputs", lambda: self.train_and_test("paper-6", "paper-6", "g80")),
            ("twelve", "3. 12 outputs", lambda: self.train_and_test(
                "paper-12", "paper-12", "g120", at=(b.generations["g80"], b.generations["g120"]))),
            ("episodes", "4. Episode length", self.episodes),
            ("wind", "5. Wind", lambda: self.train_and_test(
                "wind", "paper-12", "g120", **WIND_TRAINING)),
            ("optimizers", "6. GA vs CMA-ES", lambda: self.train_and_test(
                "cmaes", "paper-12", "g120", optimizer="cmaes")),
            ("parity", "3b, 5b. Parity: 10 training seeds, open choices, steady wind",
             self.parity_study),
            ("beyond", "7. Beyond the paper", lambda: beyond.run(self, self.quick)),
            ("flyer", "8. The dragonfly flyer", lambda: flyer.run(self, self.quick)),
            ("dragonfly", "9. The dragonfly preset", lambda: dragonfly.run(self, self.quick)),
        ]
        for key, title, step in plan:
            if key not in self.only:
                continue
            self.log(f"{title} ...")
            start = time.perf_counter()
            results[key] = step()
            self.wall[key] = time.perf_counter() - start
        self.wall["total"] = time.perf_counter() - t0
        return self.write_report(results)

    def parity_study(self) -> parity.ParityResults:
        start = time.perf_counter()
        r = parity.run(self)
        r.wall_s = time.perf_counter() - start
        return r

    def episodes(self) -> dict:
        out = {"flights": {}, "metrics": {}}
        for role, label in (("e5", "paper-12"), ("e10", "episode-10s"), ("e20", "episode-20s")):
            r = self.train_and_test(label, "paper-12", role)
            seconds = self.budget.episode[role]
            key = f"{seconds:g} s x {self.config('paper-12', 0, role)['generations']} gens"
            out["flights"][key] = r["flights"][label]
            out["metrics"][key] = r["metrics"]
        return out

    # --- the report -----------------------------------------------------------------------

    def write_report(self, results: dict) -> Path:
        fig = self.out / "figures"
        fig.mkdir(parents=True, exist_ok=True)
        if any(k not in results for k in SEED_PART):  # --only beyond, flyer, parity, dragonfly
            text = beyond_only_markdown(self, results, section_figures(results, fig), machine())
            return self._write(text, results)
        figures_made = {}
        for key, title in (("six", "6 outputs (seed Table 1)"),
                           ("twelve", "12 outputs (seed Table 2)"),
                           ("wind", "12 outputs in wind"), ("optimizers", "CMA-ES")):
            curves = {key: results[key]["metrics"]}
            if key == "optimizers":
                curves = {"GA (seed)": results["twelve"]["metrics"],
                          "CMA-ES": results[key]["metrics"]}
            figures_made[f"{key}_fitness"] = figures.fitness_curves(
                curves, fig / f"{key}_fitness.png", f"Fitness transition: {title}")
        figures_made["episodes_fitness"] = figures.fitness_curves(
            results["episodes"]["metrics"], fig / "episodes_fitness.png",
            "Fitness transition by training episode length")
        groups = {}
        for key in ("before", "six", "twelve", "episodes", "wind", "optimizers"):
            for name, flights in results[key]["flights"].items():
                label = name if key != "optimizers" else "CMA-ES"
                if key == "wind":
                    label = "wind"
                groups.setdefault(label, [f.airtime_s for f in flights])
                median = sorted(flights, key=lambda f: f.airtime_s)[len(flights) // 2]
                slug = "".join(c if c.isalnum() else "_" for c in f"{key}_{name}")
                figures_made[f"path_{slug}"] = figures.flight_path(
                    Trajectory.load(median.trajectory), fig / f"path_{slug}.png",
                    f"{name}: median flight ({median.airtime_s:.1f} s airtime)")
        figures_made["airtime"] = figures.airtime_distributions(
            groups, fig / "airtime.png", self.budget.test_seconds)
        figures_made.update(section_figures(results, fig))
        text = report_markdown(self, results, figures_made, machine())
        return self._write(text, results)

    def _write(self, text: str, results: dict) -> Path:
        path = self.out / "REPORT.md"
        write_text(path, text)
        write_text(self.out / "results.json", json.dumps(summary_json(results, self.wall),
                                                         indent=2, sort_keys=True))
        return path


def section_figures(results: dict, fig: Path) -> dict:
    """The figures of the sections beyond the seed's experiments that ``results`` holds."""
    made = {}
    for key, module in (("beyond", beyond), ("parity", parity), ("flyer", flyer),
                        ("dragonfly", dragonfly)):
        if key in results:
            made.update(module.figures(results[key], fig))
    return made


EXPERIMENTS = ("before", "six", "twelve", "episodes", "wind", "optimizers", "parity", "beyond",
               "flyer", "dragonfly")
SEED_PART = EXPERIMENTS[:6]  # the seed's experiments: a report takes all of them or none


def check_only(keys) -> tuple[str, ...]:
    """The experiments ``keys`` names (empty: all of them), or ValueError naming the problem."""
    keys = tuple(keys or ()) or EXPERIMENTS
    unknown = sorted(set(keys) - set(EXPERIMENTS))
    if unknown:
        raise ValueError(f"--only: unknown experiment(s) {', '.join(unknown)}; choose from "
                         f"{', '.join(EXPERIMENTS)}")
    if any(k in keys for k in SEED_PART) and not all(k in keys for k in SEED_PART):
        raise ValueError("--only: a report takes either every experiment of the seed (before, "
                         "six, twelve, episodes, wind, optimizers) or none of them; run parity, "
                         "beyond, flyer and dragonfly alone or with all six")
    return keys


WIND_TRAINING = {"wind.steady": [2.0, 0.0, 0.0], "wind.turbulence": "moderate"}


def summary_json(results: dict, wall: dict) -> dict:
    out = {"wall_s": wall}
    for key, r in results.items():
        if key == "beyond":
            out[key] = beyond.summary(r)
            continue
        if key == "flyer":
            out[key] = flyer.summary(r)
            continue
        if key == "parity":  # with the verdict splice puts into a stored section 3
            out[key] = parity.summary(r) | {"section3_verdict": parity_text.verdict_3(r)}
            continue
        if key == "dragonfly":
            out[key] = dragonfly.summary(r)
            continue
        out[key] = {name: [dataclasses.asdict(f) | {"trajectory": str(f.trajectory)}
                           for f in flights] for name, flights in r["flights"].items()}
    return out


def machine() -> dict:
    import mujoco

    from tombo import __version__
    from tombo.bench import _cpu_name

    return {"cores": len(os.sched_getaffinity(0)), "cpu": _cpu_name(), "commit": _commit(),
            "python": platform.python_version(), "mujoco": mujoco.__version__,
            "numpy": np.__version__, "tombo": __version__,
            "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")}


def _commit() -> str:
    """The source's git commit, when tombo runs from a checkout."""
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, cwd=Path(__file__).parent, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def reproduce(out: str | Path, *, quick: bool = False, seeds=SEEDS, threads: int | None = None,
              log: Callable[[str], None] = print, only: tuple[str, ...] | None = None) -> Path:
    """Run every experiment (or ``only`` those) and write ``OUT/REPORT.md``; returns its path."""
    return Reproduction(Path(out), quick=quick, seeds=seeds, threads=threads, log=log,
                        only=only).run()
