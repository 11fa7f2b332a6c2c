"""The reproduction pipeline end to end with tiny budgets (CI's smoke test, slow), its pieces,
and tombo plot. The report's text is tested on a fixture result (test_report_text.py)."""

import json
import struct
import subprocess
import sys

import pytest

from tombo import config as cfg
from tombo import runs
from tombo_experiments import beyond

pytest.importorskip("matplotlib")


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


@pytest.mark.slow
def test_reproduce_quick_end_to_end(tmp_path):
    """tombo reproduce --quick: every experiment runs, every figure is a picture shown in the
    report, results.json holds every arm, and the runs are what the experiments name."""
    out = tmp_path / "repro"
    proc = subprocess.run([sys.executable, "-m", "tombo.cli", "reproduce", "--out", str(out),
                           "--quick", "--seeds", "2"], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"report: {out / 'REPORT.md'}"
    report = (out / "REPORT.md").read_text()
    figures = sorted((out / "figures").glob("*.png"))
    assert len(figures) >= 10
    for fig in figures:
        w, h = _png_size(fig)
        assert w > 200 and h > 200
        assert f"(figures/{fig.name})" in report  # every figure is shown in the report
    results = json.loads((out / "results.json").read_text())
    assert set(results) == {"wall_s", "before", "six", "twelve", "episodes", "wind",
                            "optimizers", "parity", "beyond", "flyer",
                            "dragonfly"}
    assert [t["seed"] for t in results["parity"]["baseline"]] == [0, 1]  # experiment 3's runs
    assert "## 3b. " in report and "## 5b. " in report
    assert len(list((out / "runs").glob("paper-12-seed*"))) == 2
    b = results["beyond"]
    for arm in ("robust", "station", "robust_gated", "robust_wide", "steered",
                "robust_latest_mean"):
        assert [t["seed"] for t in b[arm]] == [0, 1]
    assert [len(f["airtime_s"]) for f in b["wind_flights"]["robust_wide"]] == [4, 4]
    assert set(b["ladder"]) == set(beyond.LIGHTER) and set(b["ablation"]) == set(beyond.ABLATION)
    # no turbulence and the gust across (no vertical wind): the ideal hold never leaves 10 m
    assert b["ladder"]["none"]["ideal"]["holds"][0]["rmse_m"] == [0.0] * len(beyond.SEEDS)
    for run in (out / "runs").glob("robust-gated-seed*"):  # each steered by tombo steer
        steered = cfg.loads(runs.load_controller(run / "steered.npz")["config_toml"])
        assert steered["task"]["name"] == "station" and steered["network"]["steer_gain"] > 0
        assert cfg.load(path=run / "config.toml")["task"]["upright_gate"]
    wide = cfg.load(path=next((out / "runs").glob("robust-wide-seed*")) / "config.toml")
    assert wide["task"]["w_wide"] == beyond.WIDE["task.w_wide"]
    for run in (out / "runs").glob("robust-seed*"):  # each run validated its means
        assert (run / "validation.csv").exists() and (run / "mean_latest.npz").exists()


@pytest.mark.parametrize("only, named", [("beyond,loops", "loops"), ("six,beyond", "--only")])
def test_reproduce_refuses_a_bad_only_before_any_work(tmp_path, only, named, cli):
    out = tmp_path / "repro"
    proc = cli("reproduce", "--out", out, "--quick", "--only", only, check=False)
    assert proc.returncode == 2 and named in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert not out.exists()


@pytest.mark.slow
def test_plot_a_run(tmp_path, cli):
    run = tmp_path / "run"
    cli("train", "--generations", "2", "--population", "4", "--episode-seconds", "0.2",
        "--out", run, "--quiet")
    proc = cli("plot", run, "--duration", "1")
    assert "fitness.png" in proc.stdout and "path.png" in proc.stdout
    assert _png_size(run / "fitness.png")[0] > 200
    assert _png_size(run / "path.png")[0] > 200
    assert (run / "flight.npz").exists()


def test_upside_down_counts_the_airborne_frames_with_the_body_inverted(tmp_path):
    import numpy as np

    from tombo.model import build_model, build_model_and_xml
    from tombo.trajectory import Trajectory
    from tombo_experiments.beyond import upside_down

    model, xml = build_model_and_xml()
    qpos = np.tile(build_model().key("start").qpos, (6, 1))
    qpos[[1, 4], 3:7] = [0.0, 1.0, 0.0, 0.0]  # frames 1 and 4: turned 180 degrees about x
    qpos[2, 3:7] = [np.cos(0.3), 0.0, np.sin(0.3), 0.0]  # frame 2: pitched 0.6 rad, upright
    time = np.arange(6) * 0.02
    path = tmp_path / "t.npz"
    Trajectory.from_qpos(model, time, qpos, xml, {}).save(path)
    # airborne until 0.06 s: frames 0-3, one of them upside down; frame 4 is after the landing
    assert upside_down({"trajectory": str(path), "airtime_s": 0.06}) == 0.25
    assert upside_down({"trajectory": str(path), "airtime_s": 0.08}) == 0.4


def test_ideal_hold_against_closed_forms():
    import numpy as np

    from tombo.probes import ideal_hold
    from tombo_experiments.beyond import updrafts

    dt = 0.01
    # a 3.05 m/s downdraft against a 2 m/s climb: it sinks 1.05 m/s, 10.5 mm a step, and
    # reaches the ground in step ceil(10 / 0.0105) = 953
    air, rms = ideal_hold(np.full((2000, 1), -3.05), dt, climb=2.0, sink=2.6)
    j = np.arange(1, 954)
    assert air[0] == pytest.approx(9.53)
    assert rms[0] == pytest.approx(np.sqrt(np.mean((0.0105 * j) ** 2)), rel=1e-9)
    # a wind within both limits is cancelled exactly; a 4 m/s updraft lifts it at 1.4 m/s
    t = np.arange(3000) * dt
    w = np.stack([1.5 * np.sin(t), np.full_like(t, 4.0)], axis=1)
    air, rms = ideal_hold(w, dt, climb=2.0, sink=2.6)
    assert air.tolist() == pytest.approx([30.0, 30.0]) and rms[0] < 1e-12
    j = np.arange(1, 3001)
    assert rms[1] == pytest.approx(1.4 * dt * np.sqrt(np.mean(j ** 2.0)), rel=1e-9)
    # the test's series is the moderate Dryden vertical component (sigma_w 1.54 m/s)
    from tombo import sim

    series = updrafts(300.0, sim.individual_seeds(7, 40))
    assert series.shape == (30000, 40) and 1.3 < series.std() < 1.8


def test_split_winds_are_the_parts_of_the_wind_test():
    import numpy as np

    from tombo import sim
    from tombo.wind import Wind
    from tombo_experiments.beyond import split_winds, wind_tests

    seeds = sim.individual_seeds(3001, 2)
    whole, vertical, horizontal = (
        np.array([f.next() for _ in range(2000)]) for f in
        (Wind(w, seeds, 0.01) for w in (wind_tests(300.0)["wind"],
                                        *split_winds(300.0).values())))
    np.testing.assert_array_equal(vertical[..., 2], whole[..., 2])
    np.testing.assert_array_equal(horizontal[..., :2], whole[..., :2])
    steady = np.array([-2.0, 0.0])  # before the gust (at 150 s): the steady wind alone
    np.testing.assert_array_equal(vertical[..., :2], np.broadcast_to(steady, (2000, 2, 2)))
    assert (horizontal[..., 2] == 0).all() and whole[..., 2].std() > 1.0


def test_lighter_winds_are_the_wind_test_with_its_turbulence_scaled():
    import numpy as np

    from tombo import sim
    from tombo.wind import Wind
    from tombo_experiments.beyond import lighter_winds, wind_tests

    seeds = sim.individual_seeds(3001, 2)
    test, none, light = (np.array([f.next() for _ in range(2000)]) for f in
                         (Wind(w, seeds, 0.01) for w in (wind_tests(300.0)["wind"],
                                                         *lighter_winds(300.0).values())))
    steady = np.array([-2.0, 0.0, 0.0])  # before the gust (at 150 s): the steady wind alone
    np.testing.assert_array_equal(none, np.broadcast_to(steady, (2000, 2, 3)))
    # light is the turbulence of a 15-knot wind at 20 ft, moderate a 30-knot one's: half
    np.testing.assert_allclose(light - steady, (test - steady) / 2, rtol=0, atol=1e-12)
    assert test[..., 2].std() > 1.0


def test_reproduce_never_reuses_a_run_of_another_config(tmp_path):
    from tombo.train import train
    from tombo_experiments.reproduce import Reproduction

    rep = Reproduction(tmp_path, quick=True, only=("beyond",), log=lambda text: None)
    config = rep.beyond_config("robust", 0, {})
    run = tmp_path / "runs" / "robust-seed0"
    train(cfg.load(preset="robust", overrides={"generations": 1, "population": 4,
                                               "episode.seconds": 0.2,
                                               "episode.validation_seconds": 0.2,
                                               "episode.validation_flights": 1}), run)
    with pytest.raises(runs.RunError, match="another config"):
        rep.trained("robust-seed0", config)
    assert rep.trained("robust-seed0", cfg.load(path=run / "config.toml")) == run  # reused


def test_a_stale_steered_controller_is_refused(tmp_path):
    from tombo import steering
    from tombo.train import train
    from tombo_experiments.beyond import steered

    run = tmp_path / "hover"
    train(cfg.load(preset="robust", overrides={"generations": 1, "population": 4,
                                               "episode.seconds": 0.2,
                                               "episode.validation_seconds": 0.2,
                                               "episode.validation_flights": 1}), run)
    path = steered(run)
    assert steered(run) == path  # this code's steering: reused
    # one written before a config key was added (its config text lacks the key): reused
    have = runs.load_controller(path)
    text = "\n".join(line for line in have["config_toml"].splitlines()
                     if not line.startswith("w_wide ="))
    assert text != have["config_toml"]
    path.unlink()
    runs.save_controller(path, have["genome"], text, fitness=have["fitness"],
                         generation=have["generation"])
    assert steered(run) == path
    path.unlink()
    steering.steer(run, path, gain=0.3)  # another gain than the default
    with pytest.raises(runs.RunError, match="not this code's steering"):
        steered(run)
