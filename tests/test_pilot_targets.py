"""The bench scripts of issue 20: pilot_targets.py's verdicts (its thresholds, applied to hand-made
results), path_lag.py's, pilot_speed.py's and hover_drift.py's geometry, trim_departure.py's
records."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from tombo import paths


def bench_module(name):
    """A script of bench/ imported as a module."""
    spec = importlib.util.spec_from_file_location(
        name, Path(__file__).parent.parent / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


pt = bench_module("pilot_targets")


def result(**kw):
    r = {"airtime_s": 60.0, "duration_s": 60.0, "path_rmse_m": 0.4, "horizontal_rmse_m": 0.4,
         "altitude_rmse_m": 0.1, "upside_down_fraction": 0.0, "command_limit_fraction": 0.1,
         "heading_rate": 0.5}
    return {**r, **kw}


def test_the_path_targets_are_the_issues():
    assert pt.met("eight", result(path_rmse_m=0.5))
    assert not pt.met("eight", result(path_rmse_m=0.501))
    assert not pt.met("helix", result(upside_down_fraction=0.001))  # 0 % upside down
    assert not pt.met("eight", result(airtime_s=59.0))  # it fell before the end
    assert pt.met("eight_wind", result(path_rmse_m=1.0))
    assert not pt.met("eight_wind", result(path_rmse_m=1.01))
    assert not pt.met("eight_wind", result(path_rmse_m=0.9, upside_down_fraction=0.01))
    assert pt.met("straight_1", result()) is None  # reported, no target


def test_the_hold_targets_are_the_issues():
    hold = {"airtime_s": 300.0, "duration_s": 300.0}
    assert pt.met("station_wind", result(**hold, horizontal_rmse_m=1.0, altitude_rmse_m=0.3))
    assert not pt.met("station_wind", result(**hold, horizontal_rmse_m=0.5,
                                             altitude_rmse_m=0.31))
    assert pt.met("hover", result(**hold, horizontal_rmse_m=0.3))
    assert not pt.met("hover", result(**hold, horizontal_rmse_m=0.31))


def test_the_table_counts_the_seeds_that_meet_each_target(tmp_path):
    files = []
    for i, rmse in enumerate((0.3, 0.7, 0.45)):
        f = tmp_path / f"t{i}.json"
        f.write_text(json.dumps({"tests": {"eight": result(path_rmse_m=rmse),
                                           "hover": result(horizontal_rmse_m=0.2,
                                                           heading_rate=2.0)}}))
        files.append(str(f))
    text = pt.table(files)
    eight = next(line for line in text.splitlines() if line.startswith("| figure of eight"))
    assert eight.count(", met") == 2 and eight.count(", missed") == 1
    assert eight.endswith("| 2 of 3 |")
    assert "| heading rate in the hover [rad/s] | | 2.0 | 2.0 | 2.0 | |" in text
    assert "ground speed in the hover" not in text  # (files written before it was measured)
    files[1] = tmp_path / "speed.json"
    files[1].write_text(json.dumps({"tests": {"hover": result(speed_m_s=0.617)}}))
    assert ("| ground speed in the hover, RMS [m/s] (at rest: 0) | |  | 0.62 |  | |"
            in pt.table([str(f) for f in files]))
    assert eight.startswith("| figure of eight 8 x 4 m, 1 m/s, 60 s |")
    assert "| still-air hover 60 s |" in text  # the durations flown, not the full tests'
    short = tmp_path / "quick.json"
    short.write_text(json.dumps({"tests": {"straight_1": result(duration_s=4.0)}}))
    assert pt.table([str(short)]).splitlines()[2].startswith("| straight, level, 1 m/s, 4 s |")


pl = bench_module("path_lag")


def test_the_track_errors_split_the_offset_along_across_and_up():
    # a straight path along +x at 1 m/s; the flyer 0.5 s behind, 0.2 m to its left, 0.1 m up
    t = np.linspace(0.0, 10.0, 11)
    point = np.stack([t, np.zeros_like(t), np.full_like(t, 10.0)], axis=1)
    velocity = np.tile([1.0, 0.0, 0.0], (len(t), 1))
    flyer = point + [-0.5, 0.2, 0.1]
    np.testing.assert_allclose(pl.track_errors(flyer, point, velocity),
                               np.tile([[-0.5], [0.2], [0.1]], (1, len(t))), atol=1e-12)
    # the helix, turning left at radius 2 m: a flyer at the same angle on a 1.8 m circle is
    # 0.2 m inside (left), not behind
    h = paths.helix()
    point, velocity = h.at(t[1:])  # (at t = 0 its tangent is the first segment's chord)
    inside = point * [0.9, 0.9, 1.0]
    along, cross, up = pl.track_errors(inside, point, velocity)
    np.testing.assert_allclose(along, 0.0, atol=1e-9)
    np.testing.assert_allclose(cross, 0.2, atol=1e-9)
    np.testing.assert_allclose(up, 0.0, atol=1e-12)
    # a path that stands still has no way to be behind on
    still = pl.track_errors(np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    assert np.isnan(still[:2]).all() and np.array_equal(still[2], [1.0, 1.0])


def test_drift_is_the_offsets_growth_per_minute():
    t = np.linspace(5.0, 60.0, 551)
    # 1.5 cm/s further behind every second, with a beat's wobble that does not grow
    behind = -0.015 * (t - 5.0) + 0.05 * np.sin(2 * np.pi * t)
    assert pl.drift(t, behind) == pytest.approx(-0.9, abs=0.01)  # 0.9 m per minute
    assert pl.drift(t, np.full_like(t, -0.3)) == pytest.approx(0.0, abs=1e-12)  # one that holds
    assert pl.drift(t, np.where(t > 30, np.nan, 0.01 * t)) == pytest.approx(0.6, rel=1e-9)
    assert pl.drift(t[:1], behind[:1]) == 0.0


ps = bench_module("pilot_speed")


def test_pitch_and_tilt_read_the_body_axes_as_the_trim_holds_them():
    import mujoco

    def quat(axis, angle):
        return np.r_[np.cos(angle / 2), np.sin(angle / 2) * np.asarray(axis, float)]

    def times(a, b):
        q = np.zeros(4)
        mujoco.mju_mulQuat(q, a, b)
        return q

    # bench/forward_trim.py holds the body nose down by +theta about body y
    down = np.radians(25.0)
    held = quat([0, 1, 0], down)
    # the same pitch at any heading; a roll tilts without pitching
    yawed = times(quat([0, 0, 1], 2.0), held)
    rolled = quat([1, 0, 0], np.radians(30.0))
    pitch, tilt = ps.pitch_and_tilt(np.stack([held, yawed, rolled]))
    np.testing.assert_allclose(pitch, [25.0, 25.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(tilt, [25.0, 25.0, 30.0], atol=1e-9)
    # against MuJoCo's rotation matrix for an arbitrary attitude: body x below the horizon,
    # body z from world z
    q = times(times(quat([0, 0, 1], -1.1), quat([0, 1, 0], -0.4)), quat([1, 0, 0], 0.7))
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    m = m.reshape(3, 3)
    pitch, tilt = ps.pitch_and_tilt(q[None])
    assert pitch[0] == pytest.approx(np.degrees(np.arcsin(-m[2, 0])), abs=1e-9)
    assert tilt[0] == pytest.approx(np.degrees(np.arccos(m[2, 2])), abs=1e-9)
    assert pitch[0] < 0.0  # nose up: -0.4 rad about y is nose up


def test_a_trim_record_flies_the_commands_it_was_found_with():
    ft, td = bench_module("forward_trim"), bench_module("trim_departure")
    ranges = np.tile([[0.0, 40.0], [0.0, 0.9], [-0.5, 0.5], [0.0, 1.4], [0.0, 1.4],
                      [-np.pi, np.pi]], (4, 1, 1))
    c = ft.commands_from(np.linspace(0.1, 0.9, 10), ranges)
    record = {"frequency_hz": c[0, 0], "hind_lead_rad": c[2, 5],
              **{pair: dict(zip(("amplitude", "offset", "attack_down", "attack_up"),
                                c[row, 1:5].tolist(), strict=True))
                 for pair, row in (("fore", 0), ("hind", 2))}}
    np.testing.assert_array_equal(td.commands({"commands": record}), c)
    # the rotation angle between attitudes: a turn of 30 deg about any axis, either sign of q
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    q = np.r_[np.cos(np.radians(15.0)), np.sin(np.radians(15.0)) * axis]
    level = np.array([1.0, 0.0, 0.0, 0.0])
    assert td.attitude_angle(q, level) == pytest.approx(30.0, abs=1e-9)
    assert td.attitude_angle(-q, level) == pytest.approx(30.0, abs=1e-9)
    assert td.attitude_angle(level, level) == 0.0


def test_the_speed_window_ends_where_the_flight_loses_its_height():
    t = np.arange(1, 2001) * 0.01  # 20 s of 10 ms control steps
    level = np.zeros_like(t)
    held, steps = ps.held_window(t, 20.0, level)  # never lost: the last 10 s
    assert held == pytest.approx(20.0) and t[steps[0]] == pytest.approx(10.01)
    assert t[steps[-1]] == pytest.approx(20.0)
    sinking = -0.125 * t  # 1 m below the path at 8 s: the 3 s after the first 5
    held, steps = ps.held_window(t, 20.0, sinking)
    assert held == pytest.approx(7.99)  # the last step less than 1 m off
    assert t[steps[0]] == pytest.approx(5.01) and t[steps[-1]] == pytest.approx(7.99)
    # a touch at 12 s while still at the height ends it too (the altitude NaN after it)
    down = np.where(t > 12.0, np.nan, level)
    held, steps = ps.held_window(t, 12.0, down)
    assert held == pytest.approx(12.0) and t[steps[-1]] == pytest.approx(12.0)
    assert t[steps[0]] == pytest.approx(5.01)
    # lost before 6 s: nothing measured
    held, steps = ps.held_window(t, 20.0, -0.5 * t)
    assert held == pytest.approx(1.99) and len(steps) == 0


def test_the_window_speed_is_the_rms_ground_speed_over_several_beats():
    t = np.arange(0.0, 10.0, 0.02)
    still = np.tile([1.0, -2.0], (len(t), 1))
    assert pt.window_speed(t, still) == 0.0
    steady = np.stack([0.3 * t, -0.4 * t], axis=1)  # 0.5 m/s in a straight line
    assert pt.window_speed(t, steady) == pytest.approx(0.5, rel=1e-9)
    # a 2 mm wobble at a 20 Hz beat moves it by at most 2 x 2 mm / the window (its speed
    # itself swings by 0.25 m/s)
    wobble = steady + 0.002 * np.stack([np.sin(2 * np.pi * 20 * t), 0 * t], axis=1)
    assert pt.window_speed(t, wobble) == pytest.approx(0.5, abs=2 * 0.002 / 0.24)
    assert pt.window_speed(t[:1], still[:1]) == 0.0


hd = bench_module("hover_drift")


def test_the_heading_is_the_body_x_axis_on_the_ground_unwrapped():
    # (tombo_experiments.dragonfly.headings, which the benches' heading rates read)
    yaw = np.linspace(0.0, 7.0, 50)  # more than a turn: unwrapped
    half = yaw / 2
    level = np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)  # w, x, y, z
    np.testing.assert_allclose(hd.headings(level), yaw, atol=1e-12)
    # pitched 0.4 rad nose down after the turn: the heading is the same
    pitch = np.array([np.cos(0.2), 0.0, np.sin(0.2), 0.0])
    import mujoco
    tilted = np.empty_like(level)
    for i, q in enumerate(level):
        mujoco.mju_mulQuat(tilted[i], q, pitch)
    np.testing.assert_allclose(hd.headings(tilted), yaw, atol=1e-12)


def test_a_hover_that_flies_a_circle_as_it_turns_is_told_from_one_that_spins_on_the_spot():
    t = np.arange(0.0, 295.0, 0.02)  # the bench's 50 Hz frames over the test's window
    w, r = 2.5, 0.25  # [rad/s], [m]: turning counterclockwise, 0.25 m to its right
    yaw = 0.3 + w * t
    right = np.stack([np.sin(yaw), -np.cos(yaw)], axis=1)  # the body's -y axis on the ground
    c = hd.split(t, r * right, yaw)
    # it flies forward at w r round the point: a circle of radius r, carried with the body
    assert c["spin_rad_s"] == pytest.approx(w, rel=1e-12)
    assert c["turn_rate_rad_s"] == pytest.approx(w, rel=1e-9)
    assert c["forward_speed_m_s"] == pytest.approx(w * r, rel=1e-3)
    assert c["left_speed_m_s"] == pytest.approx(0.0, abs=1e-3)
    dt = float(np.median(np.diff(t)))
    span = round(pt.SPEED_WINDOW / dt) * dt  # the window in whole frames, as the bench
    chord = 2 * r * np.sin(w * span / 2) / span  # w r, 1.6 % short
    assert c["speed_m_s"] == pytest.approx(chord, rel=1e-9)
    assert c["circle_radius_m"] == pytest.approx(chord / w, rel=1e-9)
    assert c["heading_frame_mean_m"] == pytest.approx(r, rel=1e-9)
    assert c["rms_m"] == pytest.approx(r, rel=1e-9)
    assert c["circle_rad_s"] == pytest.approx(w, abs=2 * np.pi / 295.0)  # one line's width
    assert c["spin_share"] > 0.99 and c["mean_m"] < 1e-3
    assert c["fast_rms_m"] == pytest.approx(r, rel=1e-3) and c["slow_rms_m"] < 0.01
    # the same spin on the spot, 0.25 m off the point on the ground: a standing offset
    s = hd.split(t, np.tile([0.15, -0.2], (len(t), 1)), yaw)
    assert s["mean_m"] == pytest.approx(r, rel=1e-12) and s["rms_m"] == pytest.approx(r)
    assert s["speed_m_s"] == pytest.approx(0.0, abs=1e-12)
    assert s["circle_radius_m"] == pytest.approx(0.0, abs=1e-12)
    assert s["heading_frame_mean_m"] < 2e-3  # averages out over the turns
    assert s["slow_rms_m"] < 1e-9 and s["fast_rms_m"] < 1e-9
    # turning clockwise, 0.25 m behind its point: a clockwise circle carried round with it
    back = -r * np.stack([np.cos(-yaw), np.sin(-yaw)], axis=1)
    cw = hd.split(t, back, -yaw)
    assert cw["spin_rad_s"] == pytest.approx(-w) and cw["circle_rad_s"] < 0
    assert cw["spin_share"] > 0.99 and cw["heading_frame_mean_m"] == pytest.approx(r)
    # the same clockwise circle while the body turns counterclockwise: not the spin's
    against = hd.split(t, back, yaw)
    assert against["spin_share"] < 1e-3 and against["heading_frame_mean_m"] < 2e-3
    # turning one way for 10 s and back for 10 s: no net spin, turning all the time
    back = 2.5 * (10.0 - np.abs(t % 20.0 - 10.0))
    b = hd.split(t, r * np.stack([-np.sin(back), np.cos(back)], 1), back)
    assert abs(b["spin_rad_s"]) < 0.05 and b["turn_rate_rad_s"] == pytest.approx(w, rel=0.02)
    assert b["circle_radius_m"] == pytest.approx(chord / w, rel=0.02)  # forwards, then back
    assert abs(b["forward_speed_m_s"]) < 0.05
    # a slow wander (five whole periods of 59 s) and a wobble at 1 Hz
    held = np.zeros_like(t)
    slow = hd.split(t, np.stack([0.3 * np.sin(2 * np.pi * t / 59.0), 0 * t], 1), held)
    assert slow["slow_rms_m"] == pytest.approx(0.3 / np.sqrt(2), rel=1e-3)
    assert slow["fast_rms_m"] < 1e-3 and slow["circle_radius_m"] is None
    fast = hd.split(t, np.stack([0 * t, 0.1 * np.sin(2 * np.pi * t)], 1), yaw)
    assert fast["fast_rms_m"] == pytest.approx(0.1 / np.sqrt(2), rel=1e-3)
    assert fast["spin_share"] < 1e-3  # 1 Hz is not the spin's 0.4 Hz


@pytest.mark.parametrize("module", [pt, pl, ps, hd],
                         ids=["pilot_targets", "path_lag", "pilot_speed", "hover_drift"])
def test_the_pilot_benches_refuse_a_bad_pilot_or_output_before_flying(module, tmp_path,
                                                                       monkeypatch, capsys):
    good = str(Path(__file__).parent.parent / "src" / "tombo" / "shipped" / "pilot.npz")
    missing = str(tmp_path / "missing.npz")
    flown = []
    for flies in ("fly", "flight"):
        monkeypatch.setattr(module.pilot, flies, lambda *a, **k: flown.append(a))
    out = tmp_path / "out.json"
    (tmp_path / "no").write_text("a file, not a folder")
    cases = [([missing, "--out", str(out)], "missing.npz: no such controller file"),
             ([good, "--out", str(tmp_path / "no" / "x.json")], "is a file, not a folder")]
    if module is not pt:  # the benches of several pilots check them all before the first flies
        cases.append(([good, missing, "--out", str(out)], "missing.npz: no such controller file"))
    if module is ps:
        cases += [([good, "--speeds", "1,fast"], "--speeds must be numbers"),
                  ([good, "--speeds", "1,-2"], "--speeds must be >= 0")]
    if module is pt:
        cases += [([good, "--only", "eight,bogus"], "unknown test bogus"),
                  (["--table", str(tmp_path / "gone.json")], "cannot read"),
                  (["--table", str(tmp_path / "no")], "is not one")]
    for argv, said in cases:
        monkeypatch.setattr(sys, "argv", [f"{module.__name__}.py", *argv])
        with pytest.raises(SystemExit) as stop:
            module.main()
        assert stop.value.code == 2
        assert said in capsys.readouterr().err
    assert flown == [] and not out.exists()


def test_pilot_speed_flies_the_speeds_asked_from_rest_or_moving(monkeypatch, capsys):
    """--speeds: the paths' speeds, in order; --moving: every flight starts at its path's speed
    (tombo.pilot.flight's moving), without it at rest."""
    good = str(Path(__file__).parent.parent / "src" / "tombo" / "shipped" / "pilot.npz")
    asked = []

    def fly(ready, speed, moving=False):
        asked.append((speed, moving))
        return {"asked_m_s": speed, "airtime_s": 0.0, "held_s": 0.0, "along_m_s": None,
                "commands": {}, "at_limit": {}}

    real = ps.fly_straight
    monkeypatch.setattr(ps, "fly_straight", fly)
    for extra, moving in (([], False), (["--moving"], True)):
        asked.clear()
        monkeypatch.setattr(sys, "argv", ["pilot_speed.py", good, "--speeds", "2.5,0,1", *extra])
        assert ps.main() == 0
        assert asked == [(2.5, moving), (0.0, moving), (1.0, moving)]
    capsys.readouterr()

    class Flown(Exception):
        pass

    def flight(*args, **kwargs):
        raise Flown(kwargs["moving"])

    monkeypatch.setattr(ps.pilot, "flight", flight)
    for moving in (True, False):
        with pytest.raises(Flown) as flown:
            real(ps.pilot.prepare(good), 1.0, moving)
        assert flown.value.args == (moving,)


def test_trim_departure_refuses_a_bad_trim_file_before_flying(tmp_path, monkeypatch, capsys):
    td = bench_module("trim_departure")
    monkeypatch.setattr(td, "depart", lambda *a: pytest.fail("flew before the check"))
    good = tmp_path / "trims.json"
    good.write_text(json.dumps({"speeds": []}))
    (tmp_path / "bad.json").write_text('{"trims": []}')
    (tmp_path / "bad2.json").write_text('{"speeds": [1]}')
    (tmp_path / "no").write_text("a file, not a folder")
    for argv, said in [([str(tmp_path / "missing.json")], "cannot read"),
                       ([str(good), str(tmp_path / "bad.json")], "bad.json is not a trim file"),
                       ([str(good), str(tmp_path / "bad2.json")], "bad2.json is not a trim file"),
                       ([str(good), "--out", str(tmp_path / "no" / "x.json")],
                        "is a file, not a folder")]:
        monkeypatch.setattr(sys, "argv", ["trim_departure.py", *argv])
        with pytest.raises(SystemExit) as stop:
            td.main()
        assert stop.value.code == 2
        assert said in capsys.readouterr().err


def test_the_altitude_flights_are_the_tests_paths_level_or_raised():
    pa = bench_module("path_altitude")
    got = {name: path for name, path, _ in pa.flights()}
    assert list(got) == ["helix", "helix_level_10", "helix_level_16", "eight_10", "eight_14",
                         "eight_2", "helix_from_2", "hover_10", "hover_14"]
    test = {name: path for name, path, _ in pt.tests(1.0)}
    np.testing.assert_array_equal(got["helix"].points, test["helix"].points)
    np.testing.assert_array_equal(got["eight_10"].points, test["eight"].points)
    for name, z in (("helix_level_10", 10.0), ("helix_level_16", 16.0)):
        np.testing.assert_allclose(got[name].points[:, 2], z)  # level, where the helix ends
        np.testing.assert_allclose(got[name].points[:, :2], test["helix"].points[:, :2])
    assert test["helix"].points[-1, 2] == pytest.approx(16.0)
    for name, test_name, dz in (("eight_14", "eight", 4.0), ("eight_2", "eight", -8.0),
                                ("helix_from_2", "helix", -8.0)):
        np.testing.assert_allclose(got[name].points - test[test_name].points,
                                   np.broadcast_to([0.0, 0.0, dz], test[test_name].points.shape))
        np.testing.assert_array_equal(got[name].t, test[test_name].t)
    for name, z in (("hover_10", 10.0), ("hover_14", 14.0)):
        np.testing.assert_array_equal(got[name].points, [[0.0, 0.0, z]] * 2)
        assert got[name].t[-1] == 60.0
