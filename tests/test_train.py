"""Training: configs, run directories, determinism, resume after kill -9, corrupt files."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tombo import config as cfg
from tombo import runs
from tombo.train import train

TINY = {"generations": 4, "population": 6, "episode.seconds": 0.2}


def _config(**extra):
    return cfg.load(overrides={**TINY, **extra})


def _metrics(run):
    m = runs.read_metrics(run)
    return np.stack([m[k] for k in runs.METRICS if k != "wall_s"], axis=1)


# --- configs -------------------------------------------------------------------------------

def test_presets_carry_the_seeds_settings():
    c12, c6 = cfg.load("paper-12"), cfg.load("paper-6")
    assert (c12["population"], c12["generations"], c12["network"]["outputs"]) == (50, 120, 12)
    assert (c6["generations"], c6["network"]["outputs"]) == (80, 6)
    assert c12["episode"]["seconds"] == 5.0 and c12["air"]["mode"] == "uniform"
    assert (c12["task"]["w1"], c12["task"]["w2"], c12["task"]["target_altitude"]) == (225, 2, 10)
    assert c12["ga"]["crossover_rate"] == 0.9 and c12["ga"]["mutation_rate"] == 0.05


def test_saved_config_reads_back_identically(tmp_path):
    c = _config(optimizer="cmaes", **{"wind.steady": [1.0, 2.0, 0.0], "ga.elites": 3})
    path = tmp_path / "c.toml"
    path.write_text(cfg.dumps(c))
    assert cfg.load(path=path) == c


@pytest.mark.parametrize("overrides, message", [
    ({"generatons": 3}, "unknown config key 'generatons'"),
    ({"episode.secs": 3}, "unknown config key 'episode.secs'"),
    ({"population": "many"}, "'population' must be an integer"),
    ({"air.mode": "chaotic"}, "'air.mode' must be one of 'uniform', 'random'"),
    ({"wind.steady": [1, 2]}, "'wind.steady' must be a list of 3 numbers"),
    ({"ga.mutation_rate": 2.0}, "mutation_rate"),
    ({"ga.selection": "lottery"}, "selection"),
    ({"model.scale": -1.0}, "scale"),
    ({"population": 1}, "'population' must be >= 2"),
    ({"task.tolerance": 0.0}, "[task]: task tolerance must be a positive number"),
    ({"task.wide_tolerance": -1.0}, "[task]: task wide_tolerance must be a positive number"),
    ({"network.velocity_filter": 0.05}, "[network]: network velocity_filter filters"),
])
def test_bad_configs_name_the_key(overrides, message):
    with pytest.raises(cfg.ConfigError, match=re.escape(message)):
        cfg.load(overrides=overrides)


def test_bad_config_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("generations = [")
    with pytest.raises(cfg.ConfigError, match="not valid TOML"):
        cfg.load(path=bad)
    with pytest.raises(cfg.ConfigError, match="not found"):
        cfg.load(path=tmp_path / "none.toml")


# --- runs ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("ref") / "run"
    result = train(_config(), run)
    return run, result


def test_run_directory_contents(reference):
    run, result = reference
    assert (run / "config.toml").exists() and (run / "best.npz").exists()
    assert [p.name for p in sorted((run / "checkpoints").glob("*.npz"))] == [
        f"gen_{g:06d}.npz" for g in range(1, 5)]
    m = runs.read_metrics(run)
    assert m["generation"].tolist() == [1, 2, 3, 4]
    # elitism: the best genome survives, so a generation's best never falls (uniform drag)
    assert (np.diff(m["best"]) >= 0).all()
    best = runs.load_controller(run)
    assert best["fitness"] == result.best_fitness == np.max(m["best"])
    assert best["genome"].shape == (540,)
    assert cfg.loads(best["config_toml"]) == _config()


def test_same_seed_is_bit_identical_at_any_thread_count(reference, tmp_path):
    run, result = reference
    other = train(_config(threads=1), tmp_path / "one-thread")
    np.testing.assert_array_equal(_metrics(run), _metrics(tmp_path / "one-thread"))
    np.testing.assert_array_equal(other.best_genome, result.best_genome)
    third = train(_config(seed=1), tmp_path / "seed1")
    assert not np.array_equal(third.best_genome, result.best_genome)


def test_elites_known_from_the_last_generation_are_not_flown_again(reference, tmp_path,
                                                                   monkeypatch):
    from tombo import sim
    from tombo.train import deterministic

    run, result = reference
    assert deterministic(_config())
    assert not deterministic(_config(**{"air.mode": "random"}))
    assert not deterministic(_config(**{"wind.turbulence": "light"}))
    assert not deterministic(_config(**{"start.tilt": 0.1}))
    flown = []
    original = sim.Evaluator.run

    def counting(self, request, *args, **kwargs):  # (training flies a sim.Request)
        skip = request.skip
        flown.append(self.population - (0 if skip is None else int(skip.sum())))
        return original(self, request, *args, **kwargs)

    monkeypatch.setattr(sim.Evaluator, "run", counting)
    again = train(_config(), tmp_path / "again", reuse=False)
    assert flown == [6] * 4
    flown.clear()
    reused = train(_config(), tmp_path / "reused")
    assert flown[0] == 6 and all(n <= 4 for n in flown[1:])  # the GA's 2 elites: known
    for other in (again, reused):
        np.testing.assert_array_equal(other.best_genome, result.best_genome)
    np.testing.assert_array_equal(_metrics(tmp_path / "again"), _metrics(run))
    np.testing.assert_array_equal(_metrics(tmp_path / "reused"), _metrics(run))


def test_keep_latest_holds_the_latest_generations_best(tmp_path):
    config = _config(**{"episode.keep": "latest", "start.tilt": 0.2})
    result = train(config, tmp_path / "latest")
    best = runs.load_controller(tmp_path / "latest")
    m = runs.read_metrics(tmp_path / "latest")
    assert best["generation"] == 4 and best["fitness"] == m["best"][-1]
    np.testing.assert_array_equal(best["genome"], result.best_genome)
    last = runs.load_checked(runs.checkpoint_path(tmp_path / "latest", 4), "checkpoint")
    np.testing.assert_array_equal(last["kept_genome"], best["genome"])


def test_keep_mean_holds_cmaes_mean(tmp_path):
    from tombo.optimizers.cmaes import CMAES

    config = _config(**{"episode.keep": "mean", "optimizer": "cmaes"})
    train(config, tmp_path / "mean")
    best = runs.load_controller(tmp_path / "mean")
    last = runs.load_checked(runs.checkpoint_path(tmp_path / "mean", 4), "checkpoint")
    np.testing.assert_array_equal(best["genome"], last["opt__mean"])  # pycma's own mean
    assert best["generation"] == 4
    state = runs.optimizer_state(CMAES(len(best["genome"]), population=6), last)
    np.testing.assert_array_equal(CMAES(len(best["genome"]), population=6).center(state),
                                  best["genome"])
    with pytest.raises(cfg.ConfigError, match="needs optimizer 'cmaes'"):
        _config(**{"episode.keep": "mean"})


VALIDATED = {"episode.keep": "validated", "optimizer": "cmaes", "generations": 5,
             "start.tilt": 0.2, "wind.random_speed": [0.0, 1.5], "curriculum.wind_from": 1,
             "curriculum.ramp_generations": 1, "episode.validation_seconds": 0.3,
             "episode.validation_flights": 2}


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_keep_validated_holds_the_best_validated_mean(tmp_path):
    from tombo import validation
    from tombo.model import build_model
    from tombo.optimizers.cmaes import CMAES

    config = _config(**VALIDATED)
    train(config, tmp_path / "v")
    rows = np.loadtxt(tmp_path / "v" / "validation.csv", delimiter=",", skiprows=1)
    # from the curriculum's end (generation 2), every 2 generations, and the last one
    assert rows[:, 0].tolist() == [2, 4, 5]
    best = runs.load_controller(tmp_path / "v")
    i = int(np.argmax(rows[:, 1]))
    assert best["generation"] == rows[i, 0] and best["fitness"] == rows[i, 1]
    assert rows[:, -1].tolist() == [1.0] + [float(r[1] > rows[:k + 1, 1].max())
                                            for k, r in enumerate(rows[1:])]
    # the kept genome is CMA-ES's mean after that generation
    at = runs.load_checked(runs.checkpoint_path(tmp_path / "v", int(rows[i, 0])), "checkpoint")
    n = len(best["genome"])
    state = runs.optimizer_state(CMAES(n, population=6), at)
    np.testing.assert_array_equal(CMAES(n, population=6).center(state), best["genome"])
    # flown again on a new validator, it scores the same; its still-air flights have no wind
    validator = validation.Validator(config, build_model(cfg.model_config(config)))
    assert validator.score(best["genome"], 0).score == rows[i, 1]
    still, wind = (plan for _, plan in validator.sets)
    assert still.wind_draws is None and np.abs(wind.wind_draws.steady).max() > 0.1
    np.testing.assert_array_equal(still.start[0], wind.start[0])  # the same starts
    # an interrupted run resumes to the same validations and controller
    with pytest.raises(KeyboardInterrupt):
        train(config, tmp_path / "r", progress=lambda g: (_ for _ in ()).throw(
            KeyboardInterrupt) if g.generation == 3 else None)
    train(config, tmp_path / "r", resume=True)
    assert (tmp_path / "r" / "validation.csv").read_bytes() == \
        (tmp_path / "v" / "validation.csv").read_bytes()
    np.testing.assert_array_equal(runs.load_controller(tmp_path / "r")["genome"], best["genome"])
    with pytest.raises(cfg.ConfigError, match="needs optimizer 'cmaes'"):
        _config(**{**VALIDATED, "optimizer": "ga"})
    with pytest.raises(cfg.ConfigError, match="validation_flights"):
        _config(**{**VALIDATED, "episode.validation_flights": 0})


def test_validation_wind_top_blows_the_same_draws_at_the_top_speed():
    from tombo import validation
    from tombo.model import build_model

    draws = _config(**VALIDATED)
    top = _config(**{**VALIDATED, "episode.validation_wind": "top"})
    model = build_model(cfg.model_config(draws))
    (s0, w0), (s1, w1) = (validation.Validator(c, model).sets for c in (draws, top))
    d0, d1 = w0[1].wind_draws, w1[1].wind_draws
    speed = np.hypot(d1.steady[:, 0], d1.steady[:, 1])
    np.testing.assert_allclose(speed, 1.5, rtol=1e-12)  # the top of random_speed [0, 1.5]
    assert np.hypot(d0.steady[:, 0], d0.steady[:, 1]).max() < 1.5  # draws: below it
    np.testing.assert_allclose(np.arctan2(d1.steady[:, 1], d1.steady[:, 0]),
                               np.arctan2(d0.steady[:, 1], d0.steady[:, 0]), rtol=1e-12)
    for name in ("gust_peak", "gust_start", "gust_duration"):  # the same gusts
        np.testing.assert_array_equal(getattr(d1, name), getattr(d0, name))
    np.testing.assert_array_equal(w1[1].start[0], w0[1].start[0])  # the same starts
    assert s1[1].wind_draws is None  # still air stays still
    with pytest.raises(cfg.ConfigError, match="validation_wind"):
        _config(**{**VALIDATED, "episode.validation_wind": "strongest"})


def test_resume_after_an_interruption_is_bit_identical(reference, tmp_path):
    run, result = reference
    target = tmp_path / "interrupted"

    def stop_after_two(g):
        if g.generation == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(_config(), target, progress=stop_after_two)
    assert runs.read_metrics(target)["generation"].tolist() == [1, 2]
    resumed = train(_config(), target, resume=True)
    np.testing.assert_array_equal(_metrics(target), _metrics(run))
    np.testing.assert_array_equal(resumed.best_genome, result.best_genome)
    np.testing.assert_array_equal(runs.load_controller(target)["genome"],
                                  runs.load_controller(run)["genome"])


@pytest.mark.slow
def test_kill_9_mid_generation_then_resume(tmp_path, cli):
    # long enough (40 generations) that the kill lands mid-run even on a loaded machine
    generations = 40
    uninterrupted = tmp_path / "uninterrupted"
    train(_config(generations=generations), uninterrupted)
    target = tmp_path / "killed"
    argv = [sys.executable, "-m", "tombo.cli", "train", "--generations", str(generations),
            "--population", "6", "--episode-seconds", "0.2", "--out", str(target), "--quiet"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not runs.checkpoint_path(target, 2).exists():
        assert proc.poll() is None and time.time() < deadline, "training ended early"
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # the checkpoint is the record of a generation (metrics.csv is written just after it and
    # rewritten from it on resume, so it may lag by one)
    saved = len(list((target / "checkpoints").glob("gen_*.npz")))
    assert 2 <= saved < generations
    assert len(runs.read_metrics(target)["generation"]) in (saved - 1, saved)
    (target / "checkpoints" / f".gen_{saved + 1:06d}.npz.x.tmp").write_bytes(b"half")
    cli("train", "--resume", target, "--quiet")
    np.testing.assert_array_equal(_metrics(target), _metrics(uninterrupted))
    np.testing.assert_array_equal(runs.load_controller(target)["genome"],
                                  runs.load_controller(uninterrupted)["genome"])
    assert not list(target.rglob(".*.tmp"))  # a killed write's leftovers are cleared


def test_corrupt_checkpoint_is_reported_never_used(reference, tmp_path, cli):
    run, _ = reference
    target = tmp_path / "corrupt"
    with pytest.raises(KeyboardInterrupt):
        train(_config(), target, progress=lambda g: (_ for _ in ()).throw(
            KeyboardInterrupt) if g.generation == 3 else None)
    last = runs.checkpoint_path(target, 3)
    data = last.read_bytes()
    last.write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(runs.RunError, match="corrupt or truncated"):
        train(_config(), target, resume=True)
    proc = cli("train", "--resume", target, check=False)
    assert proc.returncode == 2 and "gen_000003.npz" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_an_existing_run_is_never_overwritten(reference):
    run, _ = reference
    before = (run / "metrics.csv").read_bytes()
    with pytest.raises(runs.RunError, match="already holds a run"):
        train(_config(), run)
    assert (run / "metrics.csv").read_bytes() == before
    with pytest.raises(runs.RunError, match="config differs"):
        train(_config(seed=5), run, resume=True)


def test_cmaes_trains_and_resumes(tmp_path):
    pytest.importorskip("cma")
    c = _config(optimizer="cmaes", generations=3)
    full = train(c, tmp_path / "full")
    with pytest.raises(KeyboardInterrupt):
        train(c, tmp_path / "part", progress=lambda g: (_ for _ in ()).throw(
            KeyboardInterrupt) if g.generation == 1 else None)
    resumed = train(c, tmp_path / "part", resume=True)
    np.testing.assert_array_equal(_metrics(tmp_path / "full"), _metrics(tmp_path / "part"))
    np.testing.assert_array_equal(full.best_genome, resumed.best_genome)


def test_training_improves_beyond_the_initial_population(tmp_path):
    """The seed's GA (uniform drag: each genome's fitness is exact): the last generation's best
    and mean beat the best and the mean of the initial population, and the kept controller
    flies its recorded fitness again."""
    from tombo import sim, wings
    from tombo.controllers.ann import MLP
    from tombo.model import build_model

    c = cfg.load(overrides={"generations": 6, "population": 8, "episode.seconds": 0.5})
    result = train(c, tmp_path / "run")
    m = runs.read_metrics(tmp_path / "run")
    assert m["best"][-1] > m["best"][0] and m["mean"][-1] > m["mean"][0], (m["best"], m["mean"])
    model = build_model(cfg.model_config(c))
    net = MLP.from_genomes(result.best_genome[None], cfg.network_spec(c),
                           wings.command_ranges(model))
    again = sim.Evaluator(model, 1).run(net, c["episode"]["seconds"], seed=0,
                                        target=cfg.task(c).target)
    assert cfg.task(c).fitness(again)[0] == result.best_fitness


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_eval_reports_the_seeds_test(reference, tmp_path, cli):
    """tombo eval flies the run's kept controller in random drag: the report's altitude error
    is the recorded flight's, the same seed gives the same flight, and another seed, or
    uniform drag, another one."""
    import json

    from tombo.testflight import evaluate_controller
    from tombo.trajectory import Trajectory

    run, result = reference
    path = tmp_path / "flight.npz"
    proc = cli("eval", run, "--duration", "0.5", "--json", "--save-trajectory", path,
               "--frame-dt", "0.01")
    report = json.loads(proc.stdout)
    assert report["drag"] == "random" and report["duration_s"] == 0.5
    assert report["training_fitness"] == result.best_fitness
    traj = Trajectory.load(path)
    assert traj.meta["drag"] == "random" and traj.meta["eval_seed"] == 0
    flown = traj.time[1:] <= report["airtime_s"] + 1e-9  # the control steps' states
    error = traj.qpos[1:][flown, 2] - cfg.task(_config()).target[2]
    assert report["altitude_rmse_m"] == pytest.approx(np.sqrt(np.mean(error ** 2)), rel=1e-6)
    same = evaluate_controller(run, duration=0.5)
    assert {k: same[k] for k in KEYS} == {k: report[k] for k in KEYS}
    for other in (evaluate_controller(run, duration=0.5, seed=1),
                  evaluate_controller(run, duration=0.5, drag="uniform")):
        assert other["altitude_rmse_m"] != report["altitude_rmse_m"]


KEYS = ("airtime_s", "altitude_rmse_m", "altitude_max_error_m", "mean_up_dot", "drift_rms_m")


# --- init: a run that starts from another run's controller -----------------------------------

HOVER = {"optimizer": "cmaes", "generations": 2, "network.observations": "airspeed",
         "network.hidden": 5, "network.trim": [30.0, 0.9, 1.2]}


@pytest.fixture(scope="module")
def hover_run(tmp_path_factory):
    """A tiny hover run (CMA-ES), trained once: each test flies a copy, at tmp_path/hover."""
    pytest.importorskip("cma")
    run = tmp_path_factory.mktemp("hover") / "hover"
    train(_config(**HOVER), run)
    return run


def test_init_starts_the_search_at_the_controller(hover_run, tmp_path):
    pytest.importorskip("cma")
    from tombo.controllers.ann import transfer

    shutil.copytree(hover_run, tmp_path / "hover")
    source = runs.load_controller(tmp_path / "hover")
    station = {**HOVER, "network.observations": "airspeed_station", "task.name": "station",
               "init": str(tmp_path / "hover"), "cmaes.sigma0": 0.05}
    c = _config(**station)
    full = train(c, tmp_path / "station")
    start = runs.load_controller(tmp_path / "station" / "init.npz")
    assert start["meta"]["init"] == str(tmp_path / "hover" / "best.npz")
    spec = cfg.network_spec(c)
    np.testing.assert_array_equal(
        start["genome"], transfer(source["genome"], cfg.network_spec(_config(**HOVER)), spec))
    first = runs.load_checked(runs.checkpoint_path(tmp_path / "station", 1), "checkpoint")
    np.testing.assert_array_equal(first["opt__start"], start["genome"])
    # the first generation was drawn around the start: within a few sigma0 of it
    opt = cfg.optimizer(c, spec.size, start=start["genome"])
    asked = opt.ask(opt.init(c["seed"]))[0]
    assert np.abs(asked - start["genome"]).max() < 0.05 * 6
    # an interrupted run resumes from its own init.npz, even with the source gone
    with pytest.raises(KeyboardInterrupt):
        train(c, tmp_path / "part", progress=lambda g: (_ for _ in ()).throw(
            KeyboardInterrupt) if g.generation == 1 else None)
    (tmp_path / "hover" / "best.npz").rename(tmp_path / "moved.npz")
    resumed = train(c, tmp_path / "part", resume=True)
    np.testing.assert_array_equal(full.best_genome, resumed.best_genome)
    np.testing.assert_array_equal(_metrics(tmp_path / "station"), _metrics(tmp_path / "part"))
    # the source gone: a new run says which file is missing
    with pytest.raises(runs.RunError, match="best.npz"):
        train(c, tmp_path / "again")


def test_init_that_cannot_start_the_network_is_a_config_error(hover_run, tmp_path):
    pytest.importorskip("cma")
    shutil.copytree(hover_run, tmp_path / "hover")
    for extra, message in (({"network.hidden": 6}, "network hidden is 5, this config's 6"),
                           ({"network.observations": "velocity"}, "forward_airspeed"),
                           ({"network.trim": [0.0, 0.0, 0.0]}, "network trim"),
                           ({"model.twist_law": "held"}, "trained with model.twist_law = rowing"),
                           ({"model.amplitude_range": [0.0, 1.0]},
                            r"model.amplitude_range = \[0.0, 0.0\], this run has \[0.0, 1.0\]")):
        c = _config(**{**HOVER, **extra, "init": str(tmp_path / "hover")})
        with pytest.raises(cfg.ConfigError, match=message):
            train(c, tmp_path / "bad")
        assert not (tmp_path / "bad").exists()  # nothing written


def test_cli_init_errors_exit_2(tmp_path, cli):
    proc = cli("train", "--quiet", "--out", tmp_path / "run", "--init", tmp_path / "none.npz",
               "--generations", "1", check=False)
    assert proc.returncode == 2 and "none.npz" in proc.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_steer_makes_a_station_controller_of_a_hover_one(hover_run, tmp_path, cli):
    pytest.importorskip("cma")
    from tombo import steering
    from tombo.testflight import evaluate_controller

    shutil.copytree(hover_run, tmp_path / "hover")
    out = steering.steer(tmp_path / "hover", gain=0.5, speed=0.8)
    assert out == tmp_path / "hover" / "steered.npz"
    steered = runs.load_controller(out)
    config = cfg.loads(steered["config_toml"])
    assert config["task"]["name"] == "station"
    assert config["network"]["observations"] == "airspeed_station"
    assert (config["network"]["steer_gain"], config["network"]["steer_speed"]) == (0.5, 0.8)
    assert steered["meta"]["steered_from"] == str(tmp_path / "hover" / "best.npz")
    # steering trains nothing: the hover network, moved onto the station inputs
    from tombo.controllers.ann import transfer

    hover = runs.load_controller(tmp_path / "hover")
    np.testing.assert_array_equal(steered["genome"], transfer(
        hover["genome"], cfg.network_spec(cfg.loads(hover["config_toml"])),
        cfg.network_spec(config)))
    # the report's drift is the recorded flight's horizontal distance from the point
    from tombo.trajectory import Trajectory

    report = evaluate_controller(out, duration=0.3, seed=1, trajectory=str(tmp_path / "t.npz"),
                                 frame_dt=0.01)
    traj = Trajectory.load(tmp_path / "t.npz")
    flown = traj.time[1:] <= report["airtime_s"] + 1e-9
    drift = np.linalg.norm(traj.qpos[1:][flown, :2] - cfg.task(config).target[:2], axis=1)
    assert report["drift_rms_m"] == pytest.approx(np.sqrt(np.mean(drift ** 2)), rel=1e-6)
    assert report["drift_max_m"] == pytest.approx(drift.max(), rel=1e-6)
    before = out.read_bytes()
    with pytest.raises(cfg.ConfigError, match="exists"):  # nothing is overwritten
        steering.steer(tmp_path / "hover", out)
    assert out.read_bytes() == before
    assert cli("steer", tmp_path / "hover", "-o", tmp_path / "cli.npz").returncode == 0
    assert (tmp_path / "cli.npz").exists()


def test_steer_refuses_a_controller_without_velocity_inputs(reference, tmp_path, cli):
    run, _ = reference  # paper-12: the seed's nine inputs
    proc = cli("steer", run, "-o", tmp_path / "s.npz", check=False)
    assert proc.returncode == 2 and "observations 'seed'" in proc.stderr
    assert not (tmp_path / "s.npz").exists()
