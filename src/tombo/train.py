"""Training: ask the optimizer, fly the population, tell it the fitness, log, checkpoint.

    import tombo
    result = tombo.train(tombo.config.load("paper-12"), "runs/demo", progress=print)

One short loop (CleanRL style), ``train``. Each generation: the optimizer proposes genomes
(``tombo.optimizers``), the genomes become 9-24-12 (or 9-24-6) networks and the population flies
one episode in one batch (``Flights``: uniform drag by default, seed §4.2), the task scores each
flight (seed Eq. 2, ``tombo.tasks``), the optimizer learns from the scores, the keep-policy
(``tombo.keep``) picks the controller to keep, and the run directory (``tombo.runs``, the owner
of every file's schema) gets a metrics row, a checkpoint and, when the kept controller changes,
``best.npz``. ``resume=True`` continues from the last checkpoint and ends bit-identical to an
uninterrupted run."""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tombo import config as cfg
from tombo import keep, runs, sim, validation, variation, wings
from tombo.controllers.ann import MLP
from tombo.episodes import episode, make_evaluator
from tombo.io import write_text
from tombo.model import build_model


@dataclasses.dataclass
class Generation:
    """What the progress callback receives after each generation."""

    generation: int  # completed generations
    generations: int
    best: float  # best fitness of this generation
    mean: float
    best_ever: float
    best_airtime_s: float
    wall_s: float  # since this process started training


@dataclasses.dataclass
class TrainResult:
    run: Path
    best_genome: np.ndarray
    best_fitness: float
    metrics: np.ndarray  # (G, len(runs.METRICS))


def generation_seed(seed: int, generation: int) -> int:
    """The evaluation seed of one generation (random drag points, turbulence)."""
    return int(np.random.SeedSequence([int(seed), int(generation)]).generate_state(1)[0])


def deterministic(config: dict) -> bool:
    """Whether a genome's flight is the same in every generation: uniform drag, no turbulence,
    no per-flight variation (the seed's setting). Then a genome flown in the previous generation
    (the GA's elites) need not fly again: its result is known to the bit."""
    return (config["air"]["mode"] == "uniform" and config["wind"]["turbulence"] == "none"
            and config["episode"]["evaluations"] == 1 and not variation.varied(config)
            and config["task"]["name"] not in variation.PATH_TASKS)  # (new paths each time)


class ResultCache:
    """The previous generation's results by genome (bytes), for a deterministic episode."""

    FIELDS = ("altitude", "up_dot", "horizontal", "airtime", "touched")

    def __init__(self):
        self.rows: dict[bytes, dict] = {}

    def known(self, genomes: np.ndarray) -> np.ndarray:
        return np.array([g.tobytes() in self.rows for g in genomes], dtype=bool)

    def fill(self, result: sim.Result, genomes: np.ndarray, known: np.ndarray) -> None:
        for i in np.flatnonzero(known):
            row = self.rows[genomes[i].tobytes()]
            for name in self.FIELDS:
                getattr(result, name)[i] = row[name]

    def keep(self, result: sim.Result, genomes: np.ndarray) -> None:
        self.rows = {g.tobytes(): {name: np.copy(getattr(result, name)[i])
                                   for name in self.FIELDS}
                     for i, g in enumerate(genomes) if not result.failed[i]}


INIT = "init.npz"  # a run's start genome (config key init), on this run's network


def initial_genome(config: dict, spec) -> tuple[np.ndarray, dict]:
    """The genome of the controller ``config["init"]`` names, moved onto ``spec``'s network
    (``tombo.controllers.ann.transfer``), and the controller file (``runs.load_controller``);
    ConfigError (or RunError for a missing or corrupt file) naming the problem."""
    from tombo.controllers.ann import transfer
    from tombo.model import COMMAND_RANGE_KEYS

    source = runs.load_controller(config["init"])
    trained = cfg.loads(source["config_toml"])
    try:
        genome = transfer(source["genome"], cfg.network_spec(trained), spec,
                          altitude=float(cfg.task(trained).target[2]))
    except (ValueError, cfg.ConfigError) as e:
        raise cfg.ConfigError(f"init {source['path']} cannot start this network: {e}") from None
    for key in (*COMMAND_RANGE_KEYS, "twist_law"):  # what the same outputs command
        was, now = trained["model"][key], config["model"][key]
        if was != now:
            raise cfg.ConfigError(f"init {source['path']} was trained with model.{key} = {was}, "
                                  f"this run has {now}: its outputs would command other "
                                  f"strokes; set model.{key} = {was} or start afresh")
    return genome, source


def _identity(config: dict) -> str:
    """What a resumed run must share with its saved config: all but the thread count and the
    number of generations (a finished run may be extended; ``extensible`` says when)."""
    return cfg.identity({**config, "generations": 0})


def extensible(saved: dict, config: dict) -> str | None:
    """Why a run trained to ``saved["generations"]`` cannot be extended to
    ``config["generations"]`` and stay bit-identical to a run trained to that at once (None
    where it can). Only the validated keep-policy looks at the total: it validates the last
    generation, and its first validation is capped by it."""
    done, total = saved["generations"], config["generations"]
    if total < done:
        return f"the run has {done} generations; --generations must be at least that"
    if config["episode"]["keep"] != "validated" or total == done:
        return None
    schedule = [[validation.due(c, g) for g in range(1, done + 1)] for c in (saved, config)]
    if schedule[0] != schedule[1]:
        return ("its validations (episode.keep = 'validated', every "
                f"{config['episode']['validate_every']} and at the last generation) fall on "
                f"other generations in a run of {total}; train a new run with --generations "
                f"{total}")
    return None


def resume_checkpoint(run: Path, from_last_good: bool = False,
                      log: Callable[[str], None] | None = None) -> Path | None:
    """The checkpoint a resume starts from: the latest; where it is corrupt, RunError naming
    the newest intact one, or (``from_last_good``) that one, with the corrupt newer ones
    renamed ``*.corrupt`` (kept, never read again)."""
    last = runs.latest_checkpoint(run)
    if last is None or runs.intact(last):
        return last
    good = runs.last_good_checkpoint(run)
    if not from_last_good:
        try:
            runs.load_checked(last, "checkpoint")
        except runs.RunError as e:
            problem = str(e).splitlines()[0]
        fix = (f"resume from the last good one ({good.name}) with --from-last-good"
               if good is not None else "no intact checkpoint is left: train the run again")
        raise runs.RunError(f"{problem}\n{fix}")
    for path in runs.checkpoints(run):
        if good is None or path.name > good.name:
            path.rename(path.with_name(path.name + ".corrupt"))
            if log is not None:
                log(f"set aside {path.name} (corrupt) as {path.name}.corrupt")
    if log is not None:
        log(f"resuming from {good.name}" if good is not None else "no intact checkpoint: "
            "starting again from generation 0")
    return good


def _restamp_best(run: Path, text: str) -> None:
    """An extended run's ``best.npz`` with the extended config (as in a run trained to the new
    total at once), where no later generation improves on it: the same genome, fitness and
    generation."""
    best = run / "best.npz"
    if not best.exists() or not runs.intact(best, "controller file"):
        return  # (none yet, or torn: the next improvement writes it)
    kept = runs.load_controller(best)
    runs.save_controller(best, kept["genome"], text, fitness=kept["fitness"],
                         generation=kept["generation"], extra=kept["meta"])


class Flights:
    """How training flies a generation: its networks, one episode (the generation's seed and
    conditions, the curriculum's config), and the task's fitness aggregated per individual."""

    def __init__(self, config: dict, model, reuse: bool = True):
        self.config, self.model = config, model
        self.spec = cfg.network_spec(config)
        self.task = cfg.task(config)
        self.ranges = wings.command_ranges(model)
        self.evaluator = make_evaluator(config, model,
                                        config["population"] * config["episode"]["evaluations"])
        self.cache = ResultCache() if reuse and deterministic(config) and \
            config["backend"] == "local" else None

    def fly(self, genomes: np.ndarray, generation: int):
        """Fly generation ``generation`` (0-based): (fitness (P,), the sim.Result, the plan)."""
        config = self.config
        controller = MLP.from_genomes(genomes, self.spec, self.ranges)
        seed = generation_seed(config["seed"], generation)
        now = variation.at_generation(config, generation)  # (the curriculum's ramp, if any)
        plan = variation.Conditions.draw(now, self.model, seed, config["population"])
        known = self.cache.known(genomes) if self.cache is not None else None
        result = episode(self.evaluator, controller, now, seed, plan, skip=known)
        if self.cache is not None:
            self.cache.fill(result, genomes, known)
            self.cache.keep(result, genomes)
        task = self.task if now is config else cfg.task(now)
        return variation.aggregate(task.fitness(result), plan, config), result, plan

    def close(self) -> None:
        getattr(self.evaluator, "close", lambda: None)()  # the Ray backend's workers


def train(config: dict, out: str | Path, *, resume: bool = False,
          progress: Callable[[Generation], None] | None = None,
          reuse: bool = True, from_last_good: bool = False,
          log: Callable[[str], None] | None = None) -> TrainResult:
    """Run (or resume) a training run into the directory ``out``.

    ``resume`` continues from the last checkpoint; with more ``generations`` than the saved
    config it extends a finished run (bit-identical to a run trained to that at once; refused
    where it could not be: ``extensible``). ``from_last_good``: resume from the newest intact
    checkpoint where the last is corrupt (``resume_checkpoint``). ``reuse``: in a
    deterministic episode (``deterministic``), genomes flown in the previous generation are not
    flown again (bit-identical results; ``reuse=False`` flies them)."""
    run, text = Path(out), cfg.dumps(config)
    saved = _check_run(run, config, resume)
    model = build_model(cfg.model_config(config))
    with contextlib.ExitStack() as stack:
        flights = Flights(config, model, reuse)
        stack.callback(flights.close)
        start_genome, source = _start_genome(config, run, resume, flights.spec)
        opt = cfg.optimizer(config, flights.spec.size, start=start_genome)
        kept = keep.make(config, model, run)
        stack.callback(kept.close)
        state, rows = opt.init(config["seed"]), []
        checkpoint = resume_checkpoint(run, from_last_good, log) if resume else None
        if checkpoint is not None:
            state, rows = _restore(run, runs.load_checkpoint(checkpoint), config, opt, kept)
            if saved["generations"] != config["generations"]:  # extended: the new total
                write_text(run / "config.toml", text)
                _restamp_best(run, text)
        else:
            kept.restore(opt, state)
            _begin(run, text, start_genome, source)
        wall0 = time.perf_counter() - (rows[-1][-1] if rows else 0.0)
        for g in range(len(rows), config["generations"]):
            genomes, state = opt.ask(state)
            fitness, result, plan = flights.fly(genomes, g)
            state = opt.tell(state, genomes, fitness)
            changed = kept.update(opt, state, genomes, fitness, g + 1)
            # (after the keep-policy: the wall time counts a validation)
            rows.append(_metrics_row(g + 1, fitness, result, plan, time.perf_counter() - wall0))
            if changed:  # before the checkpoint: a resume rewrites it
                runs.save_controller(run / "best.npz", kept.genome, text, fitness=kept.fitness,
                                     generation=g + 1)
            metrics = np.array(rows)
            runs.save_checkpoint(run, g + 1, config_toml=text, metrics=metrics,
                                 kept=(kept.genome, kept.fitness), opt=opt, state=state,
                                 validation=kept.checkpoint())
            runs.write_metrics(run, metrics)
            if progress is not None:
                progress(Generation(g + 1, config["generations"], float(metrics[-1, 1]),
                                    float(metrics[-1, 2]), float(kept.fitness),
                                    float(metrics[-1, 4]), float(metrics[-1, -1])))
    return TrainResult(run, kept.genome, float(kept.fitness), np.array(rows))


def _check_run(run: Path, config: dict, resume: bool) -> dict | None:
    """The run's saved config where ``resume`` may continue it (None for a new run);
    RunError where it may not, or where a new run would overwrite one."""
    if not resume:
        if (run / "config.toml").exists() or runs.latest_checkpoint(run) is not None:
            raise runs.RunError(f"{run} already holds a run; resume it with --resume {run} or "
                                "choose another --out")
        return None
    if not (run / "config.toml").exists():
        raise runs.RunError(f"{run}: nothing to resume (no config.toml)")
    saved = cfg.load(path=run / "config.toml")
    if _identity(saved) != _identity(config):
        raise runs.RunError(f"{run}: the config differs from the run's config.toml; resume "
                            "with the saved config (only threads and generations may change)")
    why = extensible(saved, config)
    if why is not None:
        raise runs.RunError(f"{run} cannot be extended to {config['generations']} "
                            f"generations: {why}")
    return saved


def _start_genome(config: dict, run: Path, resume: bool, spec):
    """The search's start genome (config key init) and, for a new run, its source controller
    (None, None without init). The run keeps its start (init.npz): a resume needs no other
    file."""
    if not config["init"]:
        return None, None
    if resume:
        return runs.load_controller(run / INIT)["genome"], None
    return initial_genome(config, spec)


def _begin(run: Path, text: str, start_genome, source) -> None:
    """A new run's files: init.npz (with init) and config.toml."""
    if source is not None:
        runs.save_controller(run / INIT, start_genome, text, fitness=source["fitness"],
                             generation=0, extra={"init": str(source["path"]),
                                                  "init_generation": source["generation"]})
    write_text(run / "config.toml", text)


def _restore(run: Path, checkpoint: runs.Checkpoint, config: dict, opt, kept):
    """The optimizer's state and the metrics rows at ``checkpoint``; the keep-policy back to
    what it held then."""
    if _identity(cfg.loads(checkpoint.config_toml)) != _identity(config):
        raise runs.RunError(f"{checkpoint.path}: written by another config; it cannot continue "
                            "this run")
    state = checkpoint.optimizer_state(opt)
    kept.restore(opt, state, checkpoint)
    for stale in run.rglob(".*.tmp"):  # half-written files of a killed process
        stale.unlink()
    return state, list(checkpoint.metrics)


def _metrics_row(generation: int, fitness: np.ndarray, result: sim.Result,
                 plan: variation.Conditions, wall: float) -> np.ndarray:
    """One row of metrics.csv (runs.METRICS): the generation's best, mean, std, airtimes (an
    individual's shortest of its flights), failed flights."""
    ok = np.isfinite(fitness)
    i = int(np.argmax(np.where(ok, fitness, -np.inf)))
    airtime = variation.per_individual(result.airtime, plan)
    return np.array([
        generation,
        float(fitness[i]),
        float(fitness[ok].mean()) if ok.any() else -np.inf,
        float(fitness[ok].std()) if ok.any() else 0.0,
        float(airtime[i]),
        float(airtime.mean()),
        int(result.failed.sum()),
        wall,
    ])
