"""Flight paths (tombo.paths): parsing with named errors, the interpolation against closed
forms, the path observations and steering, the path task's terms and metrics, random paths."""

import json

import mujoco
import numpy as np
import pytest

from tombo import config as cfg
from tombo import observations, paths, variation
from tombo.controllers.ann import MLP, NetworkSpec
from tombo.model import build_model
from tombo.tasks import PathTask, make
from tombo.tasks.path import path_metrics

CSV = "t,x,y,z\n0,0,0,10\n1,1,0,10\n2,2,1,10.5\n"


def test_csv_and_json_give_the_same_path():
    a = paths.parse_csv(CSV)
    b = paths.parse_json(json.dumps({"points": [[0, 0, 0, 10], [1, 1, 0, 10],
                                                [2, 2, 1, 10.5]]}))
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.points, b.points)
    assert a.duration == 2.0
    # blank lines, comments and spaces are allowed
    c = paths.parse_csv("# drawn in Blender\n T , x,y ,z\n\n0, 0,0,10\n1,1,0,10\n")
    assert len(c.t) == 2


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ("x,y,z,t\n0,0,0,10\n1,1,0,10\n", "line 1: the header must be t,x,y,z"),
    ("t,x,y,z\n0,0,0,10\n1,1,zero,10\n", "line 3: '1,1,zero,10' is not four finite numbers"),
    ("t,x,y,z\n0,0,0,10\n1,1,0\n", "line 3"),
    ("t,x,y,z\n0,0,0,10\n1,1,0,nan\n", "line 3"),
    ("t,x,y,z\n0,0,0,10\n", "1 point(s); a path needs at least 2"),
    ("t,x,y,z\n0,0,0,10\n1,1,0,10\n1,2,0,10\n", "line 4: time 1 s does not increase"),
    ("t,x,y,z\n0,0,0,10\n2,1,0,10\n1,2,0,10\n", "line 4: time 1 s does not increase"),
])
def test_csv_errors_name_the_line(text, message):
    with pytest.raises(paths.PathError, match=message.replace("(", r"\(").replace(")", r"\)")):
        paths.parse_csv(text, "p.csv")


@pytest.mark.parametrize("data, message", [
    ("[1, 2]", 'no "points" list'),
    ("{points: 1}", "not valid JSON"),
    ({"points": [[0, 0, 0, 10], [1, 0, 0]]}, "point 1"),
    ({"points": [[0, 0, 0, 10], [1, 0, True, 10]]}, "point 1"),
    ({"points": [[0, 0, 0, 10], [1, 0, 0, 10], [1, 0, 0, 10]]}, "point 2: time 1 s"),
    ({"points": [[0, 0, 0, 10]]}, "at least 2"),
])
def test_json_errors_name_the_point(data, message):
    text = data if isinstance(data, str) else json.dumps(data)
    with pytest.raises(paths.PathError, match=message):
        paths.parse_json(text, "p.json")


def test_a_too_fast_segment_says_how_fast_and_the_fix():
    text = "t,x,y,z\n0,0,0,10\n1,1,0,10\n2,4,4,10\n"  # the second segment: 5 m in 1 s
    paths.parse_csv(text, max_speed=5.0)  # (exactly the limit passes)
    with pytest.raises(paths.PathError) as e:
        paths.parse_csv(text, "p.csv", max_speed=3.0, why=" (the pilot's)")
    message = str(e.value)
    assert "line 3 to line 4: 5 m/s, faster than 3 m/s (the pilot's)" in message
    assert "at least 1.667 s" in message  # 5 m at 3 m/s
    # just over the limit (the climbing helix at 1 m/s around and 0.1 m/s up: 1.005 m/s):
    # the speed shown differs from the limit
    with pytest.raises(paths.PathError, match=r"1\.005 m/s, faster than 1 m/s"):
        paths.parse_csv("t,x,y,z\n0,0,0,10\n1,1,0,10.1\n", max_speed=1.0)


def test_load_checks_the_file(tmp_path):
    with pytest.raises(paths.PathError, match="must end in .csv or .json"):
        paths.load(tmp_path / "p.txt")
    with pytest.raises(paths.PathError, match="not found"):
        paths.load(tmp_path / "missing.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00t")
    with pytest.raises(paths.PathError, match="not a text file"):
        paths.load(tmp_path / "bin.csv")
    (tmp_path / "ok.csv").write_text(CSV)
    assert len(paths.load(tmp_path / "ok.csv").t) == 3


def test_interpolation_passes_the_points_with_catmull_rom_velocities():
    p = paths.parse_csv(CSV)
    pos, vel = p.at(p.t - p.t[0])
    np.testing.assert_allclose(pos, p.points, atol=1e-12)
    # interior: (p2 - p0) / (t2 - t0); ends: the end segment's velocity
    np.testing.assert_allclose(vel[1], [1.0, 0.5, 0.25], atol=1e-12)
    np.testing.assert_allclose(vel[0], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(vel[2], [1.0, 1.0, 0.5], atol=1e-12)
    # the velocity is the derivative of the position (central differences)
    s = np.linspace(0.01, 1.99, 50)
    h = 1e-6
    numeric = (p.at(s + h)[0] - p.at(s - h)[0]) / (2 * h)
    np.testing.assert_allclose(p.at(s)[1], numeric, atol=1e-6)
    # before and after: the end points, at rest
    pos, vel = p.at(np.array([-1.0, 5.0]))
    np.testing.assert_allclose(pos, p.points[[0, -1]], atol=1e-12)
    assert not vel.any()


def test_a_straight_path_at_constant_speed_is_exact():
    p = paths.straight((1.0, 2.0, 10.0), 1.5, np.radians(30.0), 4.0, climb=0.2)
    s = np.linspace(0, 4, 17)
    pos, vel = p.at(s)
    v = np.array([1.5 * np.cos(np.radians(30)), 1.5 * np.sin(np.radians(30)), 0.2])
    np.testing.assert_allclose(pos, np.array([1.0, 2.0, 10.0]) + s[:, None] * v, atol=1e-12)
    np.testing.assert_allclose(vel, np.tile(v, (17, 1)), atol=1e-12)
    assert p.heading() == pytest.approx(np.radians(30.0))


def test_heading_is_the_first_horizontal_motion():
    p = paths.parse_csv("t,x,y,z\n0,0,0,10\n1,0,0,11\n2,0,-1,11\n")  # up, then towards -y
    assert p.heading() == pytest.approx(-np.pi / 2)
    assert paths.parse_csv("t,x,y,z\n0,0,0,10\n1,0,0,11\n").heading() == 0.0


def test_figure_eight_and_helix_have_their_sizes_and_speed():
    eight = paths.figure_eight(8.0, 4.0, speed=1.0, seconds=60.0)
    assert eight.points[:, 0].max() == pytest.approx(4.0, abs=0.01)
    assert eight.points[:, 1].min() == pytest.approx(-2.0, abs=0.01)
    assert np.all(eight.points[:, 2] == 10.0)
    np.testing.assert_allclose(eight.speeds(), 1.0, rtol=0.01)  # chords of a 1 m/s curve
    helix = paths.helix(radius=2.0, climb=0.1, speed=1.0, seconds=60.0)
    r = np.hypot(helix.points[:, 0], helix.points[:, 1])
    np.testing.assert_allclose(r, 2.0, atol=1e-12)
    assert helix.points[-1, 2] == pytest.approx(16.0)


def test_guide_samples_each_path_at_the_control_steps():
    a, b = paths.straight((0, 0, 10), 1.0, 0.0, 2.0), paths.straight((5, 0, 10), 2.0, np.pi, 2.0)
    guide = paths.Guide.sample([a, b], 0.01, 2.0)
    # the point, its velocity, and the velocity observations.AHEAD (0.5 s) later
    np.testing.assert_allclose(guide(0.5), [[0.5, 0, 10, 1, 0, 0, 1, 0, 0],
                                            [4, 0, 10, -2, 0, 0, -2, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(guide.take(np.array([1, 1]))(0.0)[:, 0], [5.0, 5.0])
    # 0.5 s before the end the velocity ahead is the end's rest; the samples reach that far
    assert observations.AHEAD == 0.5
    late = guide(1.8)
    np.testing.assert_allclose(late[:, 3:6], [[1, 0, 0], [-2, 0, 0]], atol=1e-12)
    np.testing.assert_array_equal(late[:, 6:], 0.0)
    assert guide.position.shape[1] * 0.01 > 2.0 + observations.AHEAD


def _state(yaw, pos):
    qpos, qvel = np.zeros((1, 15)), np.zeros((1, 14))
    qpos[0, :3] = pos
    mujoco.mju_axisAngle2Quat(qpos[0, 3:7], np.array([0.0, 0.0, 1.0]), yaw)
    return qpos, qvel


def test_path_observations_show_the_way_and_the_tangent_in_the_heading_frame():
    # nose along world +y; the path's point 1 m ahead, 0.5 m to the right, moving along
    # world +x (to the body's right) at 0.8 m/s and climbing at 0.2 m/s
    qpos, qvel = _state(np.pi / 2, (1.0, 1.0, 10.0))
    target = np.array([[1.5, 2.0, 10.3, 0.8, 0.0, 0.2]])
    obs = observations.observe("path", qpos, qvel, np.array([6, 8, 10, 12]), target)[0]
    np.testing.assert_allclose(obs[9], -0.3, atol=1e-12)  # the altitude less the point's
    np.testing.assert_allclose(obs[16:], [1.0, -0.5, 0.0, -0.8, 0.2], atol=1e-12)
    station = observations.observe("station", qpos, qvel, np.array([6, 8, 10, 12]),
                                   target[0, :3])[0]
    np.testing.assert_array_equal(obs[:18], station)  # the station set, then the path's three
    assert observations.names("airspeed_path")[11] == "forward_airspeed"
    with pytest.raises(ValueError, match=r"point and velocity \(P, 6\)"):
        observations.observe("path", qpos, qvel, np.array([6, 8, 10, 12]), target[0, :3])


def test_the_ahead_sets_show_a_circles_velocity_turned_by_its_rate_times_ahead():
    # a level circle of radius 2 m at 1 m/s (turn rate 0.5 rad/s): 0.5 s on, its velocity has
    # turned by 0.25 rad; the flyer on the circle at angle phi, nose along the path's tangent
    circle = paths.helix(radius=2.0, climb=0.0, speed=1.0, seconds=20.0)
    dt, w, tau = 0.01, 0.5, observations.AHEAD
    guide = paths.Guide.sample([circle], dt, 20.0)
    for t in (3.0, 7.37, 12.0):
        target = guide(t)
        pos, vel = circle.at(np.array([t]))
        yaw = np.arctan2(vel[0, 1], vel[0, 0])
        qpos, qvel = _state(yaw, pos[0])
        for name in ("path_ahead", "airspeed_path_ahead"):
            obs = observations.observe(name, qpos, qvel, np.array([6, 8, 10, 12]), target)[0]
            # the tangent along the nose; the velocity ahead turned left by w tau (the
            # interpolated circle's speed is within 0.3 % of 1 m/s: compare angles)
            now, ahead = obs[18:21], obs[21:24]
            assert np.arctan2(now[1], now[0]) == pytest.approx(0.0, abs=1e-3)
            assert np.arctan2(ahead[1], ahead[0]) == pytest.approx(w * tau, abs=1e-3)
            np.testing.assert_allclose([np.hypot(*now[:2]), np.hypot(*ahead[:2])], 1.0,
                                       rtol=3e-3)
            np.testing.assert_array_equal([now[2], ahead[2]], 0.0)
            short = observations.observe(name.replace("_ahead", ""), qpos, qvel,
                                         np.array([6, 8, 10, 12]), target)[0]
            np.testing.assert_array_equal(obs[:21], short)  # the path set, then three inputs
    assert observations.names("airspeed_path_ahead")[21:] == (
        "ahead_forward_speed", "ahead_left_speed", "ahead_climb_rate")
    with pytest.raises(ValueError, match=r"velocity ahead \(P, 9\)"):
        observations.observe("path_ahead", qpos, qvel, np.array([6, 8, 10, 12]), target[:, :6])


def test_a_path_pilot_moves_onto_the_ahead_set_by_name():
    from tombo.controllers.ann import transfer

    source = NetworkSpec(observations="airspeed_path", hidden=4)
    target = NetworkSpec(observations="airspeed_path_ahead", hidden=4)
    genome = np.random.default_rng(1).normal(size=source.size)
    moved = transfer(genome, source, target)
    w_old, w_new = source.unpack(genome[None])[0], target.unpack(moved[None])[0]
    np.testing.assert_array_equal(w_new[0, :21], w_old[0])
    np.testing.assert_array_equal(w_new[0, 21:], 0.0)  # the inputs ahead start at zero weight
    x = np.random.default_rng(2).normal(size=(5, 24))
    ranges = np.ones((4, 3, 2)) * [0, 1]
    a = MLP.from_genomes(genome[None], source, ranges)(x[:, :21])
    b = MLP.from_genomes(moved[None], target, ranges)(x)
    np.testing.assert_array_equal(a, b)


def test_steering_on_a_path_set_feeds_the_path_velocity_forward():
    spec = NetworkSpec(observations="path", steer_gain=0.5, steer_speed=1.0)
    net = MLP.from_genomes(np.zeros((1, spec.size)), spec, np.ones((4, 3, 2)) * [0, 1])
    x = np.zeros((1, 21))
    x[0, 11:13] = [1.0, 0.2]  # flying forward at 1 m/s
    x[0, 10] = 0.3
    x[0, 16:18] = [0.4, 0.0]  # the point 0.4 m ahead
    x[0, 18:21] = [0.8, 0.0, 0.3]  # moving ahead at 0.8 m/s, climbing at 0.3
    net.steer(x)
    # velocity less (path velocity + 0.5/s x the way): 1 - 0.8 - 0.2 = 0; climb 0.3 - 0.3
    np.testing.assert_allclose(x[0, 10:13], [0.0, 0.0, 0.2], atol=1e-12)


class _Result:
    """What the path task reads of a sim.Result: 2 flights, 4 steps."""

    def __init__(self, offset):
        self.time = np.arange(1, 5) * 0.01
        self.target = np.zeros((2, 4, 3))
        self.target[..., 0] = np.linspace(0, 1, 4)
        self.target[..., 2] = 10.0
        self.horizontal = self.target[..., :2] + np.array([offset, 0.0])
        self.altitude = np.full((2, 4), 10.0)
        self.up_dot = np.ones((2, 4))
        self.airtime = np.array([0.04, 0.02])
        self.failed = np.zeros(2, dtype=bool)


def test_path_task_terms_follow_the_moving_point():
    task = make("path", w1=225.0, w2=2.0, w3=100.0, position_tolerance=1.0)
    on = task.terms(_Result(0.0))
    np.testing.assert_allclose(on["position"], 4 * 100.0)  # on the point at every step
    np.testing.assert_allclose(on["altitude"], 4 * 225.0)
    off = task.terms(_Result(1.0))  # 1 m beside it: half, the altitude term as before
    np.testing.assert_allclose(off["position"], 4 * 50.0)
    np.testing.assert_allclose(off["altitude"], 4 * 225.0)
    assert list(on) == ["altitude", "position", "upright"]
    metrics = path_metrics(_Result(1.0))
    np.testing.assert_allclose(metrics["path_rmse_m"], [1.0, 1.0])
    np.testing.assert_allclose(metrics["path_max_m"], [1.0, 1.0])
    with pytest.raises(ValueError, match="path_speed"):
        PathTask(path_speed=(2.0, 1.0))


class _Moving:
    """A path at 1 m/s along x for 1 s (control steps of 25 ms) and three flights: on it, at
    rest beside it, and on it but down at 0.5 s (the held state after it)."""

    def __init__(self):
        self.time = np.arange(1, 41) * 0.025
        self.target = np.zeros((3, 40, 3))
        self.target[..., 0] = self.time
        self.target[..., 2] = 10.0
        self.horizontal = self.target[..., :2].copy()
        self.horizontal[1] = 0.0
        self.horizontal[2, 20:, 0] = self.horizontal[2, 19, 0]  # landed: held
        self.altitude = np.full((3, 40), 10.0)
        self.up_dot = np.ones((3, 40))
        self.airtime = np.array([1.0, 1.0, 0.5])
        self.failed = np.zeros(3, dtype=bool)


def test_the_velocity_term_pays_for_the_paths_velocity_while_airborne():
    task = make("path", w_velocity=100.0, velocity_scale=0.5, velocity_window=0.25)
    terms = task.terms(_Moving())
    assert list(terms)[:3] == ["altitude", "position", "velocity"]
    # the window is 10 steps, so 30 steps count: on the path each pays the whole weight; at
    # rest it is 1 m/s off, 2 scales: 1 / (2^2 + 1) each; the landed flight only its 10
    # airborne steps after the first window (0.275 .. 0.5 s)
    np.testing.assert_allclose(terms["velocity"], [30 * 100.0, 30 * 100.0 / 5, 10 * 100.0])
    assert "velocity" not in make("path").terms(_Moving())  # off by default
    tilted = _Moving()
    tilted.up_dot[:] = 0.5  # the upright gate halves it, as the point's term
    np.testing.assert_allclose(make("path", w_velocity=100.0, upright_gate=True)
                               .terms(tilted)["velocity"][0], 30 * 50.0)
    for bad in ({"velocity_scale": 0.0}, {"velocity_window": -1.0}, {"w_velocity": -1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            make("path", **bad)


def test_the_velocity_term_where_the_point_holds_still_takes_its_own_scale():
    # the point holds (a hover leg) for the first half second, then moves at 1 m/s along x;
    # the flights drift at 0.1 m/s along x from a point that holds, then keep pace with it
    class Held(_Moving):
        def __init__(self):
            super().__init__()
            self.target[..., 0] = np.maximum(self.time - 0.5, 0.0)
            self.horizontal = self.target[..., :2].copy()
            self.horizontal[..., 0] += 0.1 * self.time
            self.airtime = np.ones(3)

    held = Held()
    w = 10  # the window's steps: 0.25 s of 25 ms; step i's window holds while time[i] <= 0.5
    holds = np.sum(held.time[w:] <= 0.5 + 1e-9)
    assert holds == 10
    for hold, scale in ((0.0, 0.5), (0.1, 0.1), (0.05, 0.05)):
        task = make("path", w_velocity=1.0, velocity_scale=0.5, velocity_window=0.25,
                    hold_velocity_scale=hold)
        # 0.1 m/s off everywhere: 1 / ((0.1 / s)^2 + 1) a step, s the scale of its window
        # (the point moving over the last window: velocity_scale, whatever hold is)
        expect = holds / ((0.1 / scale) ** 2 + 1) + (30 - holds) / ((0.1 / 0.5) ** 2 + 1)
        np.testing.assert_allclose(task.terms(held)["velocity"], expect, rtol=1e-12)
    with pytest.raises(ValueError, match="hold_velocity_scale"):
        make("path", hold_velocity_scale=-0.1)


def test_random_paths_start_at_rest_and_keep_their_speeds():
    rng = np.random.default_rng(3)
    start = (1.0, -2.0, 10.0)
    for p in paths.random_paths(rng, 20, 15.0, start, speed=(0.5, 1.5), climb=0.3):
        assert p.duration >= 15.0
        np.testing.assert_array_equal(p.points[0], start)
        assert not p.at(np.array([0.0]))[1].any()  # at rest at the start
        v = p.speeds()[1:]  # the legs' chords: speed and climb within their ranges
        assert np.all(v <= np.hypot(1.5, 0.3) + 1e-9) and np.all(v >= 0.5 - 1e-9)


def test_an_arc_leg_is_the_circle_its_turn_rate_and_speed_make():
    # a quarter turn at 1 m/s over pi s: radius v / w = 2 m about (0, 2), ending at (2, 2)
    s = np.linspace(0.0, np.pi, 9)[1:]
    steps = paths._arc(0.0, np.pi / 2, 1.0, 0.2, np.pi, s)
    pos = np.cumsum(steps, axis=0)
    np.testing.assert_allclose(pos[-1], [2.0, 2.0, 0.2 * np.pi], atol=1e-12)
    np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1] - 2.0), 2.0, atol=1e-12)
    np.testing.assert_allclose(pos[:, 2], 0.2 * s, atol=1e-12)
    # the chords of 8 points: 2 R sin(theta / 2) each, theta = pi / 16
    np.testing.assert_allclose(np.hypot(steps[:, 0], steps[:, 1]), 4.0 * np.sin(np.pi / 32))
    straight = paths._arc(0.3, 0.3, 1.5, 0.0, 2.0, np.array([1.0, 2.0]))
    np.testing.assert_allclose(straight, [[1.5 * np.cos(0.3), 1.5 * np.sin(0.3), 0.0]] * 2)


def test_arc_paths_turn_steadily_and_hover_legs_hold_their_point():
    rng = np.random.default_rng(5)
    turn = np.pi / 2
    for p in paths.random_paths(rng, 10, 30.0, (0.0, 0.0, 10.0), speed=(0.5, 1.5), turn=turn,
                                arcs=True):
        assert p.duration >= 30.0
        dt = np.diff(p.t)[1:]
        assert np.all(dt <= paths.ARC_DT + 1e-12)
        # the heading between successive chords turns by at most the fastest arc's rate (a
        # leg's whole turn over its shortest length, 2 s) times the chords' times: no corners
        d = np.diff(p.points[1:, :2], axis=0)
        yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        assert np.all(np.abs(np.diff(yaw)) <= turn / 2.0 * paths.ARC_DT + 1e-9)
        v = p.speeds()[1:]
        assert np.all(v <= np.hypot(1.5, 0.3) + 1e-9)
    start = np.array([1.0, 2.0, 10.0])
    held = paths.random_paths(np.random.default_rng(6), 3, 20.0, start, hover=1.0, arcs=True)
    for p in held:  # every leg a hover: the start point throughout
        np.testing.assert_array_equal(p.points, np.broadcast_to(start, p.points.shape))
    legs = np.concatenate([p.speeds()[1:] for p in paths.random_paths(
        np.random.default_rng(7), 40, 60.0, start, speed=(0.5, 1.5), hover=0.25)])
    still = np.mean(legs == 0.0)  # ~680 legs: the share within 5 binomial sigmas of 0.25
    assert abs(still - 0.25) < 5 * np.sqrt(0.25 * 0.75 / len(legs)), (still, len(legs))
    assert np.all(legs[legs > 0] >= 0.5 - 1e-9)
    with pytest.raises(ValueError, match="path_hover"):
        make("path", path_hover=1.5)


def test_a_path_that_stops_holds_its_repeated_points_still():
    # 1 m/s along x for 2 s, a hold of 2 s at (2, 0, 10), then 1 m/s along y for 2 s
    t = np.array([0.0, 2.0, 4.0, 6.0])
    p = np.array([[0.0, 0.0, 10.0], [2.0, 0.0, 10.0], [2.0, 0.0, 10.0], [2.0, 2.0, 10.0]])
    s = np.linspace(0.0, 6.0, 601)
    swings, _ = paths.FlightPath(t, p).at(s)
    stops = paths.FlightPath(t, p, stops=True)
    pos, vel = stops.at(s)
    hold = (s >= 2.0) & (s <= 4.0)
    # Catmull-Rom: the hold's ends take the tangents (p[2] - p[0]) / 4 = (0.5, 0, 0) and
    # (p[3] - p[1]) / 4 = (0, 0.5, 0): the held point swings out and back, by
    # max |u^3 - 2u^2 + u| h |m| = 4/27 * 2 * 0.5 = 0.148 m along x (and y)
    np.testing.assert_allclose(np.abs(swings[hold] - p[1]).max(), 4 / 27, rtol=1e-3)
    np.testing.assert_allclose(pos[hold], np.broadcast_to(p[1], pos[hold].shape), atol=1e-12)
    assert not vel[hold].any()
    # the moving legs: Hermite segments from their far tangent to rest at the hold, so each
    # keeps its chord (2 m in 2 s) and meets the hold at rest: the velocity is continuous
    u = s[s <= 2.0] / 2.0  # the first leg: from m0 = (1, 0, 0) (its end segment's) to 0
    x = (-2 * u**3 + 3 * u**2) * 2.0 + (u**3 - 2 * u**2 + u) * 2.0 * 1.0
    np.testing.assert_allclose(pos[s <= 2.0, 0], x, atol=1e-12)
    np.testing.assert_allclose(vel[np.searchsorted(s, 2.0)], 0.0, atol=1e-12)
    # points that repeat no neighbour keep their Catmull-Rom tangents
    np.testing.assert_array_equal(stops._tangents[[0, 3]],
                                  paths.FlightPath(t, p)._tangents[[0, 3]])
    # random paths with stops: the same draws, their settle and hover legs still
    kw = dict(speed=(0.5, 1.5), hover=0.5)
    plain = paths.random_paths(np.random.default_rng(8), 10, 30.0, (0.0, 0.0, 10.0), **kw)
    still = paths.random_paths(np.random.default_rng(8), 10, 30.0, (0.0, 0.0, 10.0),
                               stops=True, **kw)
    swung = 0.0
    for a, b in zip(plain, still, strict=True):
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.points, b.points)
        assert b.stops and not a.stops
        for k in np.flatnonzero(np.all(np.diff(b.points, axis=0) == 0, axis=1)):
            inside = np.linspace(b.t[k], b.t[k + 1], 50) - b.t[0]
            np.testing.assert_allclose(b.at(inside)[0], np.broadcast_to(b.points[k], (50, 3)),
                                       atol=1e-12)
            swung = max(swung, np.abs(a.at(inside)[0] - a.points[k]).max())
    assert swung > 0.1  # without stops they swing
    task = make("path", path_hover=0.5, path_stops=True)
    assert all(q.stops for q in task.paths(np.random.default_rng(0), np.zeros((3, 3)), 10.0))
    assert not any(q.stops for q in make("path", path_hover=0.5).paths(
        np.random.default_rng(0), np.zeros((3, 3)), 10.0))


def test_a_path_file_stops_at_a_repeated_point(tmp_path):
    f = tmp_path / "hold.csv"
    f.write_text("t,x,y,z\n0,0,0,10\n2,2,0,10\n5,2,0,10\n7,2,2,10\n")
    path = paths.load(f)
    assert path.stops
    pos, vel = path.at(np.linspace(2.0, 5.0, 31))
    np.testing.assert_allclose(pos, np.broadcast_to([2.0, 0.0, 10.0], pos.shape), atol=1e-12)
    assert not vel.any()


def test_bench_hover_legs_measures_the_swing_of_a_hold(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "hover_legs", Path(__file__).parent.parent / "bench" / "hover_legs.py")
    hl = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hl)
    # a hold of 2 s between two 1 m/s legs at right angles (the closed form of
    # test_a_path_that_stops_holds_its_repeated_points_still): it swings by 4/27 m along x
    # and along y, not at once; with stops it stands still
    t = np.array([0.0, 2.0, 4.0, 6.0])
    p = np.array([[0.0, 0.0, 10.0], [2.0, 0.0, 10.0], [2.0, 0.0, 10.0], [2.0, 2.0, 10.0]])
    [(settle, offset, speed)] = hl.swings(paths.FlightPath(t, p))
    u = np.linspace(0.0, 1.0, 20001)
    x, y = (u**3 - 2 * u**2 + u) * 1.0, (u**3 - u**2) * 1.0  # h m = 2 s * 0.5 m/s
    assert not settle and offset == pytest.approx(np.hypot(x, y).max(), rel=1e-4)
    [(_, still, still_speed)] = hl.swings(paths.FlightPath(t, p, stops=True))
    assert speed > 0.4 and still < 1e-12 and still_speed == 0.0
    out = tmp_path / "legs.json"
    assert hl.main(["--paths", "20", "--out", str(out)]) == 0
    got = json.loads(out.read_text())
    assert got["stops"]["hover_legs"]["offset_m"]["max"] == 0.0
    assert got["swings"]["hover_legs"]["offset_m"]["median"] > 0.05
    assert got["swings"]["settle"]["count"] == 20
    assert hl.main(["--paths", "0"]) == 2
    assert hl.main(["--config", str(tmp_path / "gone.toml")]) == 2
    assert hl.main(["--out", str(tmp_path)]) == 2  # a folder
    assert "is a folder" in capsys.readouterr().err


def test_the_pilot_preset_draws_a_path_from_each_flight_start():
    config = cfg.load("pilot")
    model = build_model(cfg.model_config(config))
    plan = variation.Conditions.draw(config, model, 7, 3)
    k = config["episode"]["evaluations"]
    assert len(plan.guide) == 3 * k
    np.testing.assert_allclose(plan.guide(0.0)[:, :3], plan.start[0][:, :3], atol=1e-12)
    again = variation.Conditions.draw(config, model, 7, 3)
    np.testing.assert_array_equal(again.guide.position, plan.guide.position)  # deterministic
    # the paths have their own stream: the starts and winds are those drawn without them
    hover = cfg.load("pilot", overrides={"task.name": "station"})
    other = variation.Conditions.draw(hover, model, 7, 3)
    np.testing.assert_array_equal(other.start[0], plan.start[0])
    np.testing.assert_array_equal(other.wind_draws.steady, plan.wind_draws.steady)
    assert other.guide is None


def test_the_forward_task_flies_straight_at_its_speed_and_heading():
    config = cfg.load("pilot", overrides={"task.name": "forward", "task.forward_speed": 1.2,
                                          "task.forward_heading": 90.0,
                                          "task.forward_climb": 0.1})
    model = build_model(cfg.model_config(config))
    plan = variation.Conditions.draw(config, model, 1, 2)
    start = plan.start[0][:, :3]
    at = plan.guide(5.0)
    np.testing.assert_allclose(at[:, :3], start + 5.0 * np.array([0.0, 1.2, 0.1]), atol=1e-9)
    np.testing.assert_allclose(at[:, 3:], np.tile([0.0, 1.2, 0.1] * 2, (len(at), 1)), atol=1e-9)
    assert make("forward", forward_speed=1.2, forward_climb=0.5).top_speed == pytest.approx(1.3)
