"""The batched evaluator: observations, determinism, failures, trajectories."""

import mujoco
import numpy as np
import pytest

from tombo import observations, sim, wings
from tombo.air import AirConfig
from tombo.controllers import MLP
from tombo.model import build_model
from tombo.trajectory import Trajectory, TrajectoryError
from tombo.wind import WindConfig


@pytest.fixture(scope="module")
def model():
    return build_model()


@pytest.fixture(scope="module")
def random_model():
    return build_model(air=AirConfig(mode="random"))


def _quat(axis, angle):
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(axis, float), angle)
    return q


def test_observations_of_known_attitudes():
    qpos = np.zeros((4, 15))
    qpos[:, 2] = [10.0, 3.5, 7.0, 1.0]
    # upright; rolled by 0.3 rad about the body's x; pitched by 0.4 rad about y; upside down
    qpos[0, 3:7] = [1, 0, 0, 0]
    qpos[1, 3:7] = _quat([1, 0, 0], 0.3)
    qpos[2, 3:7] = _quat([0, 1, 0], 0.4)
    qpos[3, 3:7] = _quat([1, 0, 0], np.pi)
    qvel = np.zeros((4, 14))
    dofs = np.array([6, 8, 10, 12])
    qvel[:, dofs] = [[1, -1, 1, -1]] * 4
    obs = observations.observe("seed", qpos, qvel, dofs)  # the seed's nine (seed §3.2)
    # world up in the body frame is R^T e_z: for R = Rx(0.3) (left wing up) it is
    # (0, sin 0.3, cos 0.3); for R = Ry(0.4) (nose down) it is (-sin 0.4, 0, cos 0.4)
    np.testing.assert_allclose(obs[0, :4], [0, 1, 0, 1], atol=1e-12)
    np.testing.assert_allclose(obs[1, :4], [np.sin(0.3), np.cos(0.3), 0, 1], atol=1e-12)
    np.testing.assert_allclose(obs[2, :4], [0, 1, -np.sin(0.4), np.cos(0.4)], atol=1e-12)
    np.testing.assert_allclose(obs[3, [1, 3]], [-1, -1], atol=1e-12)
    np.testing.assert_array_equal(obs[:, 4], qpos[:, 2])
    np.testing.assert_array_equal(obs[:, 5:], [[1, -1, 1, -1]] * 4)
    # body up . world up is the cosine of the tilt
    np.testing.assert_allclose(sim.world_up_in_body(qpos)[:, 2],
                               [1, np.cos(0.3), np.cos(0.4), -1], atol=1e-12)


def test_free_fall_without_flapping_matches_gravity_at_first(model):
    # wings still: the first 0.1 s is nearly free fall (drag ~ v^2 is tiny at low speed)
    r = sim.evaluate(wings.constant(model, 0, 0, 0), 0.1, model=model, population=2)
    t = r.time
    np.testing.assert_allclose(r.altitude[0], 10 - 0.5 * 9.8 * t**2, atol=2e-3)
    assert not r.touched.any() and not r.failed.any()


def _lowest_point(model, qpos):
    """The lowest point of the dragonfly's geoms, from their poses (boxes and spheres)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    low = np.inf
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0:
            continue
        z, size = data.geom_xpos[g, 2], model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            low = min(low, z - size[0])
        else:
            low = min(low, z - np.abs(data.geom_xmat[g].reshape(3, 3)[2]) @ size)
    return low


def test_airtime_is_the_first_ground_touch(model):
    r = sim.evaluate(wings.constant(model, 0, 0, 0), 8.0, model=model, population=1,
                     record=[0])
    assert r.touched[0]
    # it fell 10 m with drag: later than a free fall would take
    assert np.sqrt(2 * 10 / 9.8) < r.airtime[0] < 8.0
    traj = r.trajectories[0]
    k = int(np.flatnonzero(np.isclose(traj.time, r.airtime[0]))[0])
    assert _lowest_point(model, traj.qpos[k]) <= 0  # touching at the airtime
    assert _lowest_point(model, traj.qpos[k - 1]) > 0  # and not one control step before


@pytest.mark.slow
def test_same_seed_same_results_at_any_thread_count(random_model):
    wind = WindConfig(steady=(2.0, 0.0, 0.0), turbulence="moderate")
    net = MLP.random(6, np.random.default_rng(3), wings.command_ranges(random_model))
    results = [sim.evaluate(net, 1.0, model=random_model, population=6, threads=n, seed=7,
                            wind=wind, record=[2]) for n in (1, 2, 2)]
    for r in results[1:]:
        np.testing.assert_array_equal(r.altitude, results[0].altitude)
        np.testing.assert_array_equal(r.up_dot, results[0].up_dot)
        np.testing.assert_array_equal(r.trajectories[2].qpos, results[0].trajectories[2].qpos)
    other = sim.evaluate(net, 1.0, model=random_model, population=6, threads=2, seed=8, wind=wind)
    assert not np.array_equal(other.altitude, results[0].altitude)


def test_random_drag_differs_between_individuals_with_the_same_controller(random_model):
    r = sim.evaluate(wings.constant(random_model, 30, 1.0, 1.4), 0.5, model=random_model,
                     population=3)
    assert not np.array_equal(r.altitude[0], r.altitude[1])


def test_a_failing_individual_is_named_and_the_others_go_on(model):
    net = MLP.random(4, np.random.default_rng(0), wings.command_ranges(model))
    clock = {"k": 0}

    def poisoned(obs):
        commands = net(obs).copy()
        clock["k"] += 1
        if clock["k"] > 30:  # individual 2 sends garbage from t = 0.3 s
            commands[2] = np.nan
        return commands

    # NaN commands stay NaN through the clip; the evaluator refuses them
    r = sim.evaluate(poisoned, 1.0, model=model, population=4)
    clean = sim.evaluate(net, 1.0, model=model, population=4)
    assert r.failed.tolist() == [False, False, True, False]
    (failure,) = r.failures
    assert failure.index == 2 and failure.time == pytest.approx(0.31)
    assert "non-finite wing command" in failure.message and "individual 2" in str(failure)
    assert np.isnan(r.altitude[2, 31:]).all()
    keep = [0, 1, 3]
    np.testing.assert_array_equal(r.altitude[keep], clean.altitude[keep])


def test_an_exploding_state_is_caught(model, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ev = sim.Evaluator(model, 3, threads=2)
    original = ev.reset

    def reset_with_a_bad_one(seeds):
        original(seeds)
        ev.qvel[1, 0] = 1e300  # a state MuJoCo will reject
    ev.reset = reset_with_a_bad_one
    r = ev.run(wings.constant(model, 30, 1.0, 1.4), 0.1)
    assert r.failed.tolist() == [False, True, False]
    assert r.failures[0].index == 1 and "MuJoCo warning" in r.failures[0].message
    # tombo's plugin library quiets MuJoCo's default handler: no MUJOCO_LOG.TXT in the cwd
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_trajectory_round_trip(tmp_path, model):
    r = sim.evaluate(wings.constant(model, 40, 1.2, 1.4), 0.2, model=model, population=2,
                     record=[1], frame_dt=0.002)
    traj = r.trajectories[1]
    assert len(traj.time) == 101 and traj.time[-1] == pytest.approx(0.2)
    path = tmp_path / "flight.npz"
    traj.save(path)
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.qpos, traj.qpos)
    np.testing.assert_array_equal(back.body_quat, traj.body_quat)
    assert back.meta["individual"] == 1
    # body poses agree with MuJoCo's kinematics of the recorded qpos
    data = mujoco.MjData(model)
    data.qpos[:] = back.qpos[-1]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(back.body_pos[-1], data.xpos[1:], atol=1e-12)
    # the wings flapped: the flap angle spans most of +-1.2 rad over the frames
    flap = back.qpos[:, 7]
    assert flap.max() > 1.0 and flap.min() < -1.0


def test_trajectory_load_errors(tmp_path):
    with pytest.raises(TrajectoryError, match="no such file"):
        Trajectory.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(TrajectoryError, match="unreadable"):
        Trajectory.load(bad)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(TrajectoryError, match="missing"):
        Trajectory.load(other)


def test_bad_arguments(model):
    with pytest.raises(ValueError, match="control_dt"):
        sim.Evaluator(model, 2, control_dt=0.01025)
    with pytest.raises(ValueError, match="population"):
        sim.Evaluator(model, 0)
    ev = sim.Evaluator(model, 2)
    with pytest.raises(ValueError, match="controller returned"):
        ev.run(lambda obs: np.zeros((2, 12)), 0.1)


@pytest.mark.slow
def test_contact_gate_leaves_landings_bit_identical(random_model):
    # random networks from 2 m in turbulence: they fall, land, bounce and lie flapping on the
    # ground (not stopped at the touch); with contacts gated or always on, the same to the bit
    wind = WindConfig(steady=(1.0, 0.5, 0.0), turbulence="moderate")
    model = build_model(air=AirConfig(mode="random"), start_altitude=2.0)
    net = MLP.random(6, np.random.default_rng(5), wings.command_ranges(model))
    runs = []
    for gated in (True, False):
        ev = sim.Evaluator(model, 6, threads=2)
        assert ev.gate.enabled
        ev.gate.enabled = gated
        flags = []
        original = ev._step

        def step(*args, ev=ev, flags=flags, original=original):
            flags.append(ev._flags.copy())
            original(*args)

        ev._step = step
        runs.append((ev.run(net, 2.0, seed=4, wind=wind, record=range(6), frame_dt=0.0005),
                     np.array(flags)))
    (gated, flags), (always, flags_on) = runs
    bit = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    contact_off = (flags & bit) != 0
    assert contact_off[:20].all() and not (flags_on & bit).any()  # off at 2 m; always on
    assert gated.touched.sum() >= 3 and not contact_off[-20:, gated.touched].any()
    for i in range(6):
        np.testing.assert_array_equal(gated.trajectories[i].qpos, always.trajectories[i].qpos)
    np.testing.assert_array_equal(gated.airtime, always.airtime)


def test_contact_gate_bounds_the_dragonfly_and_stays_off_elsewhere(model):
    gate = sim.ContactGate(model, 0.01)
    assert gate.enabled and gate.floor == 0.0
    qpos = np.zeros((200, model.nq))
    rng = np.random.default_rng(0)
    qpos[:, 2] = 5.0
    qpos[:, 3:7] = rng.normal(size=(200, 4))
    qpos[:, 3:7] /= np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    qpos[:, 7:] = rng.uniform(-np.pi, np.pi, size=(200, model.nq - 7))
    for q in qpos:  # every geom within the radius, at any attitude and wing angle
        assert 5.0 - _lowest_point(model, q) <= gate.radius
    # at 3 m (2.86 m clear): still; falling at 60 m/s (2 x 0.6 m + 1 m of slack < 2.86 m) and
    # at 100 m/s (3 m); spinning at 1000 rad/s (2 x 2.74 m + 1 m); a NaN velocity
    qvel = np.zeros((5, model.nv))
    qvel[1, 2], qvel[2, 2], qvel[3, 4], qvel[4, 3] = -60.0, -100.0, 1000.0, np.nan
    high = np.array([[0, 0, 3.0, 1, 0, 0, 0] + [0] * 8] * 5, float)
    assert gate.may_touch(high, qvel).tolist() == [False, False, True, True, True]
    spec = mujoco.MjSpec.from_string(model_xml := sim_scene_with_a_rock())
    assert not sim.ContactGate(spec.compile(), 0.01).enabled, model_xml


def sim_scene_with_a_rock() -> str:
    """The dragonfly scene with a box on the floor: the gate cannot bound that."""
    from tombo.model import build_spec

    spec = build_spec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[1, 1, 1], pos=[0, 0, 1])
    return spec.to_xml()


def test_a_request_is_checked_against_the_population_naming_the_field(model):
    ev = sim.Evaluator(model, 3, threads=1)
    net = wings.constant(model, 30, 1.0, 1.4)
    ranges = wings.command_ranges(model)
    bad = [(sim.Request(net, 0.001), "seconds must cover at least one control step"),
           (sim.Request(net, 0.1, seeds=np.arange(2)), r"seeds must be \(3,\), got \(2,\)"),
           (sim.Request(net, 0.1, record=[3]), r"record: individuals are 0..2, got \[3\]"),
           (sim.Request(net, 0.1, frame_dt=0.0007), "frame_dt must be a whole number"),
           (sim.Request(net, 0.1, skip=np.zeros(2, bool)), r"skip must be \(3,\) bool"),
           (sim.Request(net, 0.1, start=(np.zeros((3, 2)), np.zeros((3, model.nv)))),
            "start must be qpos"),
           (sim.Request(MLP.random(2, np.random.default_rng(0), ranges), 0.1),
            "the controller holds 2 networks, the population is 3")]
    for request, message in bad:
        with pytest.raises(ValueError, match=message):
            ev.run(request)
    with pytest.raises(TypeError, match="give seed in the Request"):
        ev.run(sim.Request(net, 0.1), seed=3)
    ok = sim.Request(net, 0.1, seed=5, record=[2]).validated(3, model, ev.control_dt)
    assert ok.seeds.dtype == np.uint64 and ok.seeds.shape == (3,) and ok.record == (2,)
    # the arguments make the same request
    a = ev.run(sim.Request(net, 0.1, seed=5))
    for b in (ev.run(net, 0.1, seed=5), ev.run(net, seconds=0.1, seed=5)):
        np.testing.assert_array_equal(a.altitude, b.altitude)


@pytest.mark.filterwarnings("ignore:turbulence 'light'")
def test_a_slice_of_a_request_flies_as_those_individuals_do_in_the_whole(random_model):
    rng = np.random.default_rng(2)
    net = MLP.random(5, rng, wings.command_ranges(random_model))
    from tombo.wind import draw_winds

    draws = draw_winds(rng, 5, speed=(0.5, 2.0), gust=1.0, gust_window=(0.0, 0.2))
    whole = sim.Request(net, 0.3, seed=9, wind=WindConfig(turbulence="light"), wind_draws=draws,
                        record=[1, 3], skip=np.array([False, False, False, True, False]))
    everyone = sim.Evaluator(random_model, 5, threads=1).run(whole)
    part = whole.validated(5, random_model, 0.01).take(2, 5)
    assert part.record == (1,) and part.skip.tolist() == [False, True, False]
    assert part.controller.population == 3
    np.testing.assert_array_equal(part.controller.w1, net.w1[2:5])
    three = sim.Evaluator(random_model, 3, threads=1).run(part)
    np.testing.assert_array_equal(three.altitude, everyone.altitude[2:5])
    np.testing.assert_array_equal(three.trajectories[1].qpos, everyone.trajectories[3].qpos)
    assert np.isnan(three.altitude[1]).all()  # the skipped one


def test_the_network_takes_and_repeats_its_rows():
    rng = np.random.default_rng(0)
    net = MLP.random(3, rng, np.tile([[0.0, 1.0]], (4, 3, 1)))
    twice = net.repeat(2)
    assert twice.population == 6
    for name in MLP.WEIGHTS:
        np.testing.assert_array_equal(getattr(twice, name)[4], getattr(net, name)[2])
        np.testing.assert_array_equal(getattr(net.take([2, 0]), name)[1], getattr(net, name)[0])
    obs = rng.normal(size=(3, 9))
    np.testing.assert_array_equal(twice(np.repeat(obs, 2, axis=0))[1::2], net(obs))


def test_a_slice_of_a_request_with_a_moving_target_takes_its_paths(model):
    """A path's moving target (tombo.paths.Guide) is sliced with the individuals it guides."""
    from tombo.paths import Guide

    pos = np.arange(5 * 4 * 3, dtype=float).reshape(5, 4, 3)
    guide = Guide(0.01, pos, -pos)
    net = MLP.random(5, np.random.default_rng(0), wings.command_ranges(model))
    request = sim.Request(net, 0.02, target=guide).validated(5, model, 0.01)
    assert request.target is guide
    part = request.take(1, 3)
    # the point and velocity at sample 1, the velocity ahead at the last sample (4 samples)
    np.testing.assert_array_equal(part.target(0.01),
                                  np.concatenate([pos[1:3, 1], -pos[1:3, 1], -pos[1:3, 3]], 1))
    with pytest.raises(ValueError, match="the moving target guides 5 simulations, the population"):
        sim.Request(net.take(slice(0, 3)), 0.02, target=guide).validated(3, model, 0.01)
