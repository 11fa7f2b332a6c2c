"""The dragonfly preset (issue 18): its natural-flight costs, the dragonfly trim, what the
simulation records for them, and the preset itself."""

import dataclasses

import numpy as np
import pytest

from tombo import config as cfg
from tombo import sim, tasks, wings
from tombo.controllers.ann import MLP, NetworkSpec
from tombo.model import ModelConfig, build_model
from tombo.tasks.base import natural_terms


def _result(T=6, P=2, K=6, airtime=None, commands=None, yaw_rate=None):
    """A synthetic sim.Result of P flights of T control steps at 10 ms, hovering at 10 m."""
    time = np.arange(1, T + 1) * 0.01
    ones = np.ones((P, T))
    return sim.Result(time, 10.0 * ones, ones, np.full(P, T * 0.01) if airtime is None
                      else np.asarray(airtime, dtype=float), np.zeros(P, bool), np.zeros(P, bool),
                      [], {}, np.zeros(P, np.uint64), np.zeros((P, T, 2)), np.zeros((P, T)), 1e-3,
                      commands=np.full((P, T, 4, K), 0.5) if commands is None else commands,
                      yaw_rate=np.zeros((P, T)) if yaw_rate is None else yaw_rate)


def test_command_rate_cost_is_exact_zero_when_steady_and_the_weight_when_bang_bang():
    T = 6
    bang = np.zeros((2, T, 4, 6))
    bang[0, 1::2] = 1.0  # flight 0: every command jumps end to end at every step
    bang[1] = 0.3  # flight 1: steady
    r = _result(T, commands=bang)
    terms = natural_terms(r, w_command_rate=100.0)
    assert set(terms) == {"command_rate"}
    # the first step has no previous command: T - 1 jumps of mean square 1
    assert terms["command_rate"][0] == -100.0 * (T - 1)
    assert terms["command_rate"][1] == 0.0
    half = bang.copy()
    half[0, 1::2] = 0.5  # half the range: a quarter of the cost
    assert natural_terms(_result(T, commands=half), w_command_rate=100.0)["command_rate"][0] \
        == pytest.approx(-25.0 * (T - 1), rel=1e-15)


def test_turn_cost_grows_with_the_square_of_the_rate_and_is_capped():
    r = _result(4, yaw_rate=np.array([[0.5] * 4, [-3.0] * 4]))
    turn = natural_terms(r, w_turn=50.0, turn_scale=1.0)["turn"]
    assert turn[0] == pytest.approx(-50.0 * 0.25 * 4, rel=1e-15)
    assert turn[1] == -50.0 * 4  # beyond turn_scale: the whole weight, either way round
    assert natural_terms(r, w_turn=50.0, turn_scale=2.0)["turn"][0] == \
        pytest.approx(-50.0 * 0.0625 * 4, rel=1e-15)
    assert natural_terms(r) == {}  # every weight 0: no term at all


def test_after_the_touch_every_step_costs_the_whole_weight_so_landing_saves_nothing():
    # flight 0 lands after 2 of 6 steps, flight 1 flies them all; both steady and not turning
    r = _result(6, airtime=[0.02, 0.06])
    terms = natural_terms(r, w_command_rate=100.0, w_turn=50.0)
    assert terms["command_rate"].tolist() == [-400.0, 0.0]
    assert terms["turn"].tolist() == [-200.0, 0.0]
    # a flight that jumps its commands at every airborne step pays no more than the landed one
    bang = np.full((2, 6, 4, 6), 0.5)
    bang[1, 1::2] = 1.0
    bang[1, ::2] = 0.0
    worst = natural_terms(_result(6, airtime=[0.02, 0.06], commands=bang), w_command_rate=100.0)
    assert worst["command_rate"][1] == -500.0 >= -500.0 and worst["command_rate"][0] == -400.0


def test_the_hover_task_adds_the_costs_only_where_weighted():
    r = _result(5, yaw_rate=np.full((2, 5), 2.0))
    plain = tasks.make("hover")
    assert set(plain.terms(r)) == {"altitude", "upright"}
    task = tasks.make("hover", w_command_rate=10.0, w_turn=3.0)
    terms = task.terms(r)
    assert list(terms) == ["altitude", "upright", "command_rate", "turn"]
    assert terms["turn"].tolist() == [-15.0, -15.0]
    assert (task.fitness(r) == plain.fitness(r) - 15.0).all()
    for name in tasks.TASKS:  # every task that takes the keys charges the costs
        terms = tasks.make(name, w_command_rate=1.0, w_turn=1.0).terms(r)
        assert {"command_rate", "turn"} <= set(terms), name
        # 2 rad/s beyond turn_scale 1: the whole w_turn at each of the 5 steps
        assert terms["turn"].tolist() == [-5.0, -5.0], name
    with pytest.raises(ValueError, match="turn_scale"):
        tasks.make("hover", turn_scale=0.0)


def _wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def _spinning(heading, airtime=None, target=None, dt=0.01):
    """A hovering flight (P, T) of the given headings [rad] at control steps of ``dt``."""
    heading = np.atleast_2d(np.asarray(heading, dtype=float))
    P, T = heading.shape
    r = _result(T, P, airtime=airtime)
    return dataclasses.replace(r, time=np.arange(1, T + 1) * dt, heading=heading, target=target)


def test_spin_cost_reads_the_steady_rotation_not_the_beats_wobble():
    t = np.arange(1, 501) * 0.01  # 5 s at 100 Hz; a window of 1 s is 100 steps
    steady = _wrap(3.0 * t)  # 3 rad/s, wrapped through +-pi every ~2 s
    wobble = 0.3 * np.sin(2 * np.pi * 20.0 * t)  # a 20 Hz beat's yaw wobble, no net turn
    r = _spinning([steady, wobble, _wrap(-3.0 * t + 1.0)])
    spin = natural_terms(r, w_spin=40.0, spin_scale=1.0, spin_window=1.0)["spin"]
    # 400 steps after the first whole window, each (3/1)^2 / ((3/1)^2 + 1) = 0.9 of w_spin
    assert spin[0] == pytest.approx(-40.0 * 0.9 * 400, rel=1e-12)
    assert spin[2] == pytest.approx(spin[0], rel=1e-12)   # either way round
    assert abs(spin[1]) < 1e-20                            # whole beats in a window: 0
    # a beat that does not fit the window: the rate moves by at most 2 A / W = 0.6 rad/s
    odd = natural_terms(_spinning([0.3 * np.sin(2 * np.pi * 20.5 * t)]), w_spin=1.0,
                        spin_scale=1.0)["spin"][0]
    bound = 0.6 ** 2 / (0.6 ** 2 + 1)
    assert -bound * 400 <= odd < -0.01 * 400   # some cost, within the bound at every step
    # the per-step turn term cannot tell them apart: the wobble's peak rate is 38 rad/s
    assert natural_terms(dataclasses.replace(r, yaw_rate=np.gradient(
        np.unwrap(r.heading, axis=1), 0.01, axis=1)), w_turn=1.0)["turn"][1] < -100
    # half the weight at spin_scale, and a window of 0.5 s counts from step 50
    half = natural_terms(r, w_spin=40.0, spin_scale=3.0, spin_window=0.5)["spin"][0]
    assert half == pytest.approx(-40.0 * 0.5 * 450, rel=1e-12)
    assert natural_terms(r) == {}


def test_spin_cost_after_the_touch_is_the_whole_weight():
    t = np.arange(1, 301) * 0.01
    r = _spinning([np.zeros(300), np.zeros(300)], airtime=[1.5, 3.0])
    spin = natural_terms(r, w_spin=10.0, spin_window=1.0)["spin"]
    assert spin.tolist() == [-10.0 * 150, 0.0]  # still, then 150 steps landed
    assert t[149] == pytest.approx(1.5)


def test_path_spin_cost_asks_for_the_paths_own_turn():
    dt, T, omega, radius = 0.01, 600, 0.5, 2.0
    t = np.arange(1, T + 1) * dt
    circle = np.stack([radius * np.cos(omega * t), radius * np.sin(omega * t),
                       np.full(T, 10.0)], axis=1)
    held = np.broadcast_to(circle[:1], (T, 3))  # a point that holds (a hover leg)
    target = np.stack([circle, circle, held])
    facing = _wrap(omega * t + np.pi / 2)  # the way along the circle
    r = _spinning([facing, np.zeros(T), facing], target=target)
    task = tasks.make("path", w_spin=20.0, spin_scale=1.0, spin_window=1.0)
    asked = task.asked_rate(r)
    # the circle's way turns at omega (its chord over a window turns as the circle)
    np.testing.assert_allclose(asked[0, 200:], omega, rtol=1e-9)
    assert (asked[2] == 0.0).all()                        # a point that holds asks no turn
    spin = task.terms(r)["spin"]
    assert abs(spin[0]) < 1e-12                           # turning with the path: free
    s2 = (omega / 1.0) ** 2
    # not turning on a circle: (0 - omega) costs, from a whole window of the way after the
    # start (way: 100 steps; its rate: 100 more)
    assert spin[1] == pytest.approx(-20.0 * s2 / (s2 + 1) * (T - 200), rel=1e-9)
    # turning on a held point: omega costs from the first whole window
    assert spin[2] == pytest.approx(-20.0 * s2 / (s2 + 1) * (T - 100), rel=1e-9)
    assert "spin" not in tasks.make("path").terms(r)
    for bad in ({"spin_scale": 0.0}, {"spin_window": -1.0}, {"w_spin": -1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            tasks.make("hover", **bad)


def test_the_simulation_records_the_heading():
    model = build_model(ModelConfig())
    ev = sim.Evaluator(model, 2, threads=1)
    r = ev.run(wings.constant(model, 30.0, 1.0, 1.2), 0.1, seed=1)
    assert r.heading.shape == r.altitude.shape and np.isfinite(r.heading).all()
    from tombo.observations import heading

    cos_yaw, sin_yaw = heading(ev.qpos)  # the state after the last control step
    np.testing.assert_array_equal(r.heading[:, -1], np.arctan2(sin_yaw, cos_yaw))


@pytest.fixture(scope="module")
def anax():
    return build_model(ModelConfig(flyer="anax"))


def test_a_zero_network_sends_the_dragonfly_trim(anax):
    trim = (23.0, 0.8, 0.1, 0.698, 0.14, 1.0)
    spec = NetworkSpec(outputs=18, observations="airspeed", hidden=4, dragonfly_trim=trim)
    net = MLP.from_genomes(np.zeros((2, spec.size)), spec, wings.command_ranges(anax))
    c = net(np.zeros((2, 16)))
    assert c.shape == (2, 4, 6)
    np.testing.assert_allclose(c[:, :, :5], np.broadcast_to(trim[:5], (2, 4, 5)), rtol=1e-12)
    np.testing.assert_allclose(c[:, 2:, 5], 1.0, rtol=1e-12)  # the hind wings' lead
    assert (c[:, :2, 5] == 0.0).all()  # the fore wings: none
    # no trim: the middle of every range, as before
    plain = MLP.from_genomes(np.zeros((1, spec.size)), dataclasses.replace(
        spec, dragonfly_trim=(0.0,) * 6), wings.command_ranges(anax))
    np.testing.assert_allclose(plain(np.zeros((1, 16)))[0, 0, :5], [20.0, 0.45, 0.0, 0.7, 0.7])
    with pytest.raises(ValueError, match="dragonfly_trim"):
        NetworkSpec(outputs=12, dragonfly_trim=trim)
    with pytest.raises(ValueError, match="6 finite"):
        NetworkSpec(outputs=18, dragonfly_trim=(1.0, 2.0))


def test_a_hind_trim_sets_the_hind_wings_apart(anax):
    """network.hind_trim: a zero network sends the fore wings dragonfly_trim's four stroke
    commands and the hind wings hind_trim's (a trim of bench/forward_trim.py, whose pairs
    differ); the frequency and the hind lead stay dragonfly_trim's."""
    trim = (27.0, 0.74, 0.47, 0.65, 1.34, 2.86)
    hind = (0.81, 0.17, 0.61, 1.29)
    spec = NetworkSpec(outputs=18, observations="airspeed", hidden=4, dragonfly_trim=trim,
                       hind_trim=hind)
    c = MLP.from_genomes(np.zeros((1, spec.size)), spec, wings.command_ranges(anax))(
        np.zeros((1, 16)))[0]
    np.testing.assert_allclose(c[:2, 1:5], np.broadcast_to(trim[1:5], (2, 4)), rtol=1e-12)
    np.testing.assert_allclose(c[2:, 1:5], np.broadcast_to(hind, (2, 4)), rtol=1e-12)
    np.testing.assert_allclose(c[:, 0], 27.0, rtol=1e-12)
    np.testing.assert_allclose(c[2:, 5], 2.86, rtol=1e-12)
    with pytest.raises(ValueError, match="set network.dragonfly_trim too"):
        NetworkSpec(outputs=18, hind_trim=hind)
    with pytest.raises(ValueError, match="4 finite"):
        NetworkSpec(outputs=18, dragonfly_trim=trim, hind_trim=(1.0, 2.0))
    with pytest.raises(cfg.ConfigError, match="hind_trim"):
        cfg.load(preset="pilot", overrides={"network.hind_trim": [1, 2]})


def test_the_fast_trim_is_scheduled_by_the_forward_airspeed(anax):
    """network.fast_trim: a zero network sends dragonfly_trim's stroke at forward airspeed 0
    and below, fast_trim's (its hind wings fast_hind_trim's) at fast_speed and above, and in
    between each command on the straight line between the two at forward / fast_speed."""
    slow = (20.0, 0.85, 0.0, 1.047, 0.14, 2.9)
    fast, fast_hind = (27.0, 0.74, 0.47, 0.65, 1.34, 2.86), (0.81, 0.17, 0.61, 1.29)
    spec = NetworkSpec(outputs=18, observations="airspeed_path", hidden=4, dragonfly_trim=slow,
                       fast_trim=fast, fast_hind_trim=fast_hind, fast_speed=2.5)
    net = MLP.from_genomes(np.zeros((5, spec.size)), spec, wings.command_ranges(anax))
    obs = np.zeros((5, 21))
    obs[:, 11] = [-1.0, 0.0, 1.0, 2.5, 4.0]  # the forward airspeed
    obs[:, 12] = 3.0  # sideways: no part of the schedule
    c = net(obs)
    low = np.array([[*slow[:5], 0.0]] * 2 + [[*slow[:5], slow[5]]] * 2)
    high = np.array([[*fast[:5], 0.0]] * 2 + [[fast[0], *fast_hind, fast[5]]] * 2)
    for row, s in enumerate([0.0, 0.0, 0.4, 1.0, 1.0]):
        np.testing.assert_allclose(c[row], low + s * (high - low), rtol=1e-12, atol=1e-12)
    # the schedule reads the forward airspeed as sensed, before any steering moves it
    steered = MLP.from_genomes(np.zeros((5, spec.size)), dataclasses.replace(
        spec, steer_gain=2.0, steer_speed=1.0), wings.command_ranges(anax))
    moved = obs.copy()
    moved[:, 16:18] = [3.0, 0.0]  # the way to the point ahead: steering lowers input 11
    np.testing.assert_allclose(steered(moved), c, rtol=1e-12, atol=1e-12)
    # without fast_trim: dragonfly_trim's at every speed, as before
    plain = MLP.from_genomes(np.zeros((5, spec.size)), dataclasses.replace(
        spec, fast_trim=(0.0,) * 6, fast_hind_trim=(0.0,) * 4), wings.command_ranges(anax))
    np.testing.assert_allclose(plain(obs), np.broadcast_to(low, (5, 4, 6)), rtol=1e-12)
    with pytest.raises(ValueError, match="set network.dragonfly_trim too"):
        NetworkSpec(outputs=18, observations="airspeed", fast_trim=fast)
    with pytest.raises(ValueError, match="set network.fast_trim too"):
        NetworkSpec(outputs=18, dragonfly_trim=slow, fast_hind_trim=fast_hind)
    with pytest.raises(ValueError, match="velocities"):
        NetworkSpec(outputs=18, observations="seed", dragonfly_trim=slow, fast_trim=fast)
    with pytest.raises(ValueError, match="fast_speed"):
        NetworkSpec(outputs=18, observations="airspeed", dragonfly_trim=slow, fast_trim=fast,
                    fast_speed=0.0)
    with pytest.raises(cfg.ConfigError, match="fast_speed must be > 0"):  # unused, still checked
        cfg.load(preset="pilot", overrides={"network.fast_speed": -1.0})


def test_the_simulation_records_the_commands_sent_and_the_rate_of_turn(anax):
    """The commands as fractions of their ranges, as clipped; the rate of turn about world up
    against the one of the recorded attitude (every physics step: 2 dq/dt q*, over the
    last step) of a flyer spun about its body's up axis, gravity off."""
    ranges = wings.command_ranges(anax)
    lo, hi = ranges[..., 0], ranges[..., 1]
    command = lo + np.array([0.0, 0.5, 0.75, 0.1, 0.9, 0.5]) * (hi - lo)  # 0 Hz: no beat
    command[:, 1] = hi[:, 1] + 1.0  # beyond its range: clipped to 1

    def controller(obs):
        return np.broadcast_to(command, (obs.shape[0], 4, 6))

    anax.opt.gravity[:] = 0.0
    ev = sim.Evaluator(anax, 2, threads=1)
    qpos = np.tile(anax.key("start").qpos, (2, 1))
    qvel = np.zeros((2, anax.nv))
    qvel[0, 5], qvel[1, 5] = 2.0, -1.0  # body z rate [rad/s]
    dt = anax.opt.timestep
    r = ev.run(controller, 0.05, seed=1, start=(qpos, qvel), record=[0, 1], frame_dt=dt)
    want = np.array([0.0, 1.0, 0.75, 0.1, 0.9, 0.5])
    np.testing.assert_allclose(r.commands[0, 0, 0], want, rtol=1e-12)
    assert r.commands.shape == (2, 5, 4, 6)
    steps = int(round(ev.control_dt / dt))
    ends = np.arange(1, 5) * steps  # the frames at the ends of control steps 1-4
    for i in (0, 1):
        q = r.trajectories[i].body_quat[:, 0]
        dq = (q[ends] - q[ends - 1]) / dt  # Euler: the step's new velocity moved it
        w, x, y, z = (0.5 * (q[ends] + q[ends - 1])).T
        # world angular velocity: 2 dq/dt conj(q); its z part
        rate = 2 * (-dq[:, 0] * z - dq[:, 1] * y + dq[:, 2] * x + dq[:, 3] * w)
        np.testing.assert_allclose(r.yaw_rate[i, :4], rate, rtol=1e-6)
    assert r.yaw_rate[0, 0] > 1.0 and r.yaw_rate[1, 0] < -0.5  # the way it was spun


def test_the_dragonfly_preset_and_every_other_preset_leaves_the_costs_off():
    config = cfg.load(preset="dragonfly")
    assert config["model"]["flyer"] == "anax" and config["network"]["outputs"] == 18
    assert config["wind"]["turbulence"] == "wind" and config["optimizer"] == "cmaes"
    t = config["task"]
    assert t["w_command_rate"] > 0 and t["w_turn"] > 0 and t["upright_gate"]
    # the test's wind (from 180 deg) lies outside the training's directions
    a, b = config["wind"]["random_directions"]
    assert not a <= 180.0 <= b and not a <= -180.0 <= b
    for name in ("paper-12", "paper-6", "robust", "station"):
        other = cfg.load(preset=name)
        assert other["task"]["w_command_rate"] == other["task"]["w_turn"] == 0.0
        assert other["network"]["dragonfly_trim"] == [0.0] * 6
    with pytest.raises(cfg.ConfigError, match="dragonfly_trim"):
        cfg.load(preset="paper-12", overrides={"network.dragonfly_trim": [1, 1, 0, 0, 0, 0]})


def test_the_wing_kinematics_of_synthetic_strokes_are_read_back():
    """Sinusoidal flaps of known frequency, amplitudes and hind lead, a pitch held on each
    half-stroke: kinematics() gives them back (first harmonics over whole beats)."""
    from tombo_experiments.dragonfly import kinematics

    dt, f = 0.0005, 25.0
    t = np.arange(0, 0.2, dt)
    lead = np.radians(60.0)
    angles = {}
    for w, amp, phase in (("fore_left", 0.7, 0.0), ("fore_right", 0.7, 0.0),
                          ("hind_left", 0.8, lead), ("hind_right", 0.8, lead)):
        flap = 0.1 + amp * np.sin(2 * np.pi * f * t + phase)
        falling = np.gradient(flap, dt) < 0  # positive flap raises the wing
        angles[f"{w}_flap"] = flap
        angles[f"{w}_twist"] = np.where(falling, np.radians(50.0), np.radians(180.0 - 10.0))
    k = kinematics(t, angles, dt)
    assert k["frequency_hz"] == pytest.approx(f, rel=1e-3)
    assert k["flap_amplitude_deg"]["fore_left"] == pytest.approx(np.degrees(0.7), rel=1e-3)
    assert k["flap_amplitude_deg"]["hind_left"] == pytest.approx(np.degrees(0.8), rel=1e-3)
    assert k["hind_lead_deg"] == pytest.approx(60.0, abs=0.2)
    assert k["hind_lead_right_deg"] == pytest.approx(60.0, abs=0.2)
    assert k["attack_down_deg"]["fore_left"] == pytest.approx(50.0, abs=1e-9)
    assert k["attack_up_deg"]["hind_left"] == pytest.approx(10.0, abs=1e-9)


def test_transfer_may_add_a_fast_trim_and_then_commands_the_same_at_rest(anax):
    """A network without a fast trim onto one with: the same commands at forward airspeed 0
    and below, others beyond; a network with one refuses another or none."""
    from tombo.controllers.ann import transfer

    rng = np.random.default_rng(11)
    trim, fast = (20.0, 0.85, 0.0, 1.047, 0.14, 2.9), (27.0, 0.74, 0.47, 0.65, 1.34, 2.86)
    plain = NetworkSpec(outputs=18, observations="airspeed_path", hidden=5, dragonfly_trim=trim)
    scheduled = dataclasses.replace(plain, fast_trim=fast)
    genome = 0.3 * rng.normal(size=plain.size)
    moved = transfer(genome, plain, scheduled)
    np.testing.assert_array_equal(moved, genome)
    ranges = wings.command_ranges(anax)
    obs = rng.uniform(-1, 1, (6, 21))
    obs[:3, 11] = [-2.0, -0.5, 0.0]
    obs[3:, 11] = [0.5, 1.5, 3.0]
    a = MLP.from_genomes(moved[None].repeat(6, 0), scheduled, ranges)(obs)
    b = MLP.from_genomes(genome[None].repeat(6, 0), plain, ranges)(obs)
    np.testing.assert_allclose(a[:3], b[:3], rtol=1e-12, atol=1e-12)
    assert (np.abs(a[3:] - b[3:]).max(axis=(1, 2)) > 1e-3).all()
    with pytest.raises(ValueError, match="network fast_trim is"):
        transfer(moved, scheduled, plain)
    with pytest.raises(ValueError, match="network fast_speed is 3.0, this config's 2.0"):
        transfer(moved, scheduled, dataclasses.replace(scheduled, fast_speed=2.0))
