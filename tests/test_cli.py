"""The command line with tiny budgets, through ``tombo.cli.main`` in this process (the
``cli`` fixture; test_cli_errors.py runs the real command line in a subprocess)."""

import json

import numpy as np
import pytest

from tombo.trajectory import Trajectory


@pytest.mark.filterwarnings("ignore::tombo.wind.FrozenFieldWarning")  # (light at 2 m/s)
def test_simulate_json_and_trajectory(tmp_path, cli):
    path = tmp_path / "flight.npz"
    proc = cli("simulate", "--population", "3", "--seconds", "0.3", "--json",
                 "--drag", "random", "--wind", "2,0,0", "--turbulence", "light",
                 "--save-trajectory", str(path), "--record", "1")
    summary = json.loads(proc.stdout)
    assert summary["population"] == 3 and summary["failed"] == []
    assert summary["airtime_s"]["min"] == pytest.approx(0.3)
    traj = Trajectory.load(path)
    assert traj.meta["individual"] == 1
    assert traj.time[-1] == pytest.approx(0.3) and np.isfinite(traj.qpos).all()


def test_constant_commands_and_a_plain_summary(cli):
    proc = cli("simulate", "--population", "2", "--seconds", "0.2", "--controller",
                 "constant", "--commands", "40,1.2,1.4", "--gust", "0,0,3", "--gust-at", "0.05",
                 "--gust-seconds", "0.1")
    assert "2 dragonflies" in proc.stdout and "0 failed" in proc.stdout


def test_negative_wind_vectors_need_no_equals_sign(cli):
    proc = cli("simulate", "--population", "1", "--seconds", "0.05", "--json",
                 "--wind", "-2,0,0", "--gust", "-1,0,0", "--gust-at", "0.01")
    assert json.loads(proc.stdout)["failed"] == []


@pytest.mark.parametrize("args, message", [
    (("simulate", "--wind", "1,2"), "--wind must be three numbers"),
    (("simulate", "--commands", "fast"), "--commands must be F,A,TAU"),
    (("simulate", "--commands", "60,1,1"), "frequency 60 is outside the command range 0 .. 40"),
    (("simulate", "--points", "99"), "square number of points"),
    (("simulate", "--scale", "-1"), "scale must be a positive number"),
    (("simulate", "--population", "0"), "--population"),
    (("simulate", "--turbulence", "gale"), "invalid choice"),
    (("simulate", "--save-trajectory", "x.npz", "--record", "9", "--population", "2"),
     "--record"),
])
def test_bad_input_is_one_line_and_exit_2(args, message, cli):
    proc = cli(*args, check=False)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_bench_json_keys(cli):
    proc = cli("bench", "--population", "4", "--seconds", "0.05", "--repeats", "1", "--json")
    r = json.loads(proc.stdout)
    for key in ("open_loop_sim_steps_per_s", "closed_loop_sim_steps_per_s", "ratio",
                "air_cost_ratio"):
        assert np.isfinite(r[key]) and r[key] > -1
    assert r["open_loop_sim_steps_per_s"] > 0 and r["closed_loop_sim_steps_per_s"] > 0


def test_info(cli):
    proc = cli("info")
    assert "tombo.air" in proc.stdout and "MuJoCo 4.0.1" in proc.stdout


def test_steer_help_gives_the_steering_defaults(cli):
    # (the CLI builds its help without importing tombo.steering: the defaults are text there)
    from tombo import steering

    text = " ".join(cli("steer", "--help").stdout.split())
    assert f"(default {steering.GAIN:g})" in text and f"(default {steering.SPEED:g})" in text
