"""The wing-beat plugin (tombo.wings) and the wing commands (tombo.wings module).

References are physics, not earlier outputs: the quasi-steady drag of a flat plate rotating
about its root, the weight m g, the symmetry of a flat stroke, and the oscillator's own
definition (phi advances by 2 pi f dt, the flap angle A sin phi turns at +-A).
"""

import mujoco
import numpy as np
import pytest

from tombo import wings
from tombo.air import AirConfig
from tombo.model import WINGS, ModelConfig, build_model, weight

TWIST = 1.4  # the rowing stroke's upstroke feathering [rad]
SHARPNESS = 3.0  # tombo.wings' default smooth-step sharpness (dragonfly.xml sets the same)
SEED_AIR = AirConfig(law="drag", mode="uniform", points=100)  # the seed's drag-only air


def _state(model, data):
    """The wings instance's state as (4, 3): phi, A_filtered, tau_filtered per wing."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, "wings")
    adr = model.plugin_stateadr[i]
    return data.plugin_state[adr:adr + 3 * len(WINGS)].reshape(len(WINGS), 3)


def _command(model, data, commands):
    data.ctrl[wings.actuator_ids(model).ravel()] = np.broadcast_to(commands, (4, 3)).ravel()


def _held_stroke(model, commands, strokes, transient_strokes=4):
    """Beat with the body held still; per step after the transient: the vertical air force."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    _command(model, data, commands)
    root = data.qpos[:7].copy()
    per_stroke = int(round(1.0 / (commands[0] * model.opt.timestep)))
    fz = []
    for i in range((transient_strokes + strokes) * per_stroke):
        data.qpos[:7], data.qvel[:6] = root, 0.0  # the body held (wings move relative to it)
        mujoco.mj_step(model, data)
        if i >= transient_strokes * per_stroke:
            # the root's translational generalised force is the air's world force on the whole
            # model (the servos act between the wings and the body: internal)
            fz.append(data.qfrc_passive[2])
    return np.array(fz)


def _quasi_steady_lift(model, f, amplitude, twist):
    """Mean vertical drag of four plates beating about their roots, drag law, perfect tracking.

    A point at span r moves at omega r normal to the span; the large face sees n.V =
    omega r |cos theta|, a chord edge omega r |sin theta| (area ratio t / c), and the drag
    law's force -k (n.V) V points against V, whose vertical part is cos(q). Summed over the
    span: 1/2 C_D rho c L^3 / 3 |omega| omega cos q (|cos theta| + t / c |sin theta|).
    Neglected: the points' velocity from the twist rate (at the stroke reversals).
    """
    chord, span, thick = 2 * model.geom_size[model.geom("fore_left").id]
    phi = 2 * np.pi * (np.arange(20000) + 0.5) / 20000
    q = amplitude * np.sin(phi)
    omega = amplitude * 2 * np.pi * f * np.cos(phi)
    h = 0.5 * (1 + np.tanh(SHARPNESS * np.cos(phi)) / np.tanh(SHARPNESS))
    theta = twist * h
    area = np.abs(np.cos(theta)) + thick / chord * np.abs(np.sin(theta))
    k = 0.5 * SEED_AIR.cd * SEED_AIR.rho * chord * span**3 / 3
    return 4 * k * np.mean(-np.abs(omega) * omega * np.cos(q) * area)


@pytest.fixture(scope="module")
def model():
    return build_model(air=SEED_AIR)


def test_rowing_lifts_more_than_the_weight_with_the_body_held(model):
    top = wings.command_ranges(model)[0, :, 1]
    f, amplitude = top[0], top[1]
    assert TWIST <= top[2]
    fz = _held_stroke(model, np.array([f, amplitude, TWIST]), strokes=10)
    lift = fz.mean()
    w = weight(model)
    assert lift >= 1.5 * w, (lift / w)
    # and it is the drag law's own number: the quasi-steady plate estimate, within 10 %
    reference = _quasi_steady_lift(model, f, amplitude, TWIST)
    assert lift == pytest.approx(reference, rel=0.10), (lift / w, reference / w)


def test_a_flat_stroke_gives_no_mean_vertical_force(model):
    # drag only and twist 0: the downstroke and the upstroke are mirror images in time, so
    # their drags cancel over a stroke (no lift without feathering)
    top = wings.command_ranges(model)[0, :, 1]
    fz = _held_stroke(model, np.array([top[0], top[1], 0.0]), strokes=10)
    w = weight(model)
    assert abs(fz.mean()) < 0.1 * w, fz.mean() / w
    assert np.abs(fz).max() > 1.0 * w  # yet each half-stroke pushes hard: the cancellation


def test_frequency_changes_keep_the_phase_and_the_flap_target_continuous(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    dt = model.opt.timestep
    amplitude, f_top = 1.0, wings.command_ranges(model)[0, 0, 1]
    omega = ModelConfig().servo_omega  # the servo bandwidth the model was built with
    # switch mid-stroke, at arbitrary phases: 40 Hz, 13.7 Hz, held still, 27.3 Hz, 40 Hz, for
    # 37, 33, ... ms each
    schedule = [(f, int(round(ms * 1e-3 / dt)))
                for f, ms in [(40.0, 37), (13.7, 33), (0.0, 31), (27.3, 41), (40.0, 39)]]
    _command(model, data, [40.0, amplitude, 0.5])
    for _ in range(int(round(0.05 / dt))):  # let the amplitude filter settle
        mujoco.mj_step(model, data)
    flap = np.array([model.joint(f"{w}_flap").qposadr[0] for w in WINGS])
    f_old, targets = 40.0, []
    for f, steps in schedule:
        phi0 = _state(model, data)[:, 0].copy()
        # the target's velocity A 2 pi f cos(phi) jumps by this much at the switch
        dv = amplitude * 2 * np.pi * abs(f - f_old) * np.abs(np.cos(phi0))
        _command(model, data, [f, amplitude, 0.5])
        for k in range(steps):
            before = _state(model, data)[:, 0].copy()
            mujoco.mj_step(model, data)
            s = _state(model, data)
            # exactly 2 pi f dt per step, mod 2 pi
            advance = np.mod(s[:, 0] - before, 2 * np.pi)
            advance = np.where(advance > np.pi + 1e-9, advance - 2 * np.pi, advance)
            np.testing.assert_allclose(advance, 2 * np.pi * f * dt, atol=1e-12)
            assert ((s[:, 0] >= 0) & (s[:, 0] < 2 * np.pi)).all()
            targets.append(s[:, 1] * np.sin(s[:, 0]))
            error = np.abs(targets[-1] - data.qpos[flap])
            # the wing lags a velocity step by about dv / omega (the servo's bandwidth), up to
            # 3x that: kp = omega^2 / invweight0 is tuned for one hinge alone with the body free,
            # while the four hinges switching together feel several times that inertia (the
            # body does not roll), a lower bandwidth; it is back on the stroke after 20 ms
            assert (error <= 3 * dv / omega + 0.005).all(), (f, k, error, dv / omega)
            if k * dt >= 0.02:
                assert (error < 0.01 * amplitude).all(), (f, k, error)
        f_old = f
    # the target moves at most A * 2 pi f_max dt per step: it never jumps
    jumps = np.abs(np.diff(np.array(targets), axis=0))
    assert jumps.max() <= amplitude * 2 * np.pi * f_top * dt + 1e-12


def _tracking_error(model, seed, changes, twist_target):
    """Random amplitude and twist commands every 10 ms at 35 Hz, in flight: the largest gap
    between the hinges and their targets (the flap A sin phi; the twist ``twist_target(state)``
    from the filtered commands), and the final altitude."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    r = wings.command_ranges(model)
    rng = np.random.default_rng(seed)
    flap = np.array([model.joint(f"{w}_flap").qposadr[0] for w in WINGS])
    twist = np.array([model.joint(f"{w}_twist").qposadr[0] for w in WINGS])
    worst = 0.0
    for _ in range(changes):
        commands = rng.uniform(r[..., 0], r[..., 1])
        commands[:, 0] = 35.0
        _command(model, data, commands)
        for _ in range(int(round(0.01 / model.opt.timestep))):
            mujoco.mj_step(model, data)
            s = _state(model, data)
            worst = max(worst, np.abs(s[:, 1] * np.sin(s[:, 0]) - data.qpos[flap]).max(),
                        np.abs(twist_target(s) - data.qpos[twist]).max())
    return worst, data.qpos[2]


def test_amplitude_and_twist_changes_are_followed_exactly_in_flight(model):
    # the filtered A and tau have a continuous velocity that the servo feeds forward: random
    # amplitude and twist commands every 10 ms, at a fixed frequency, are tracked to round-off
    def rowing(s):
        return s[:, 2] * 0.5 * (1 + np.tanh(SHARPNESS * np.cos(s[:, 0])) / np.tanh(SHARPNESS))

    worst, altitude = _tracking_error(model, 4, 50, rowing)
    assert worst < 1e-9, worst
    assert altitude != 10.0  # it was flying, not held


def test_flap_direction_is_the_sign_of_the_flap_velocity_and_flips_twice_a_stroke(model):
    f, amplitude, seconds = 25.0, 1.0, 1.0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    _command(model, data, [f, amplitude, TWIST])
    dofs = wings.flap_dofs(model)
    flap = np.array([model.joint(f"{w}_flap").qposadr[0] for w in WINGS])
    for _ in range(int(round(0.1 / model.opt.timestep))):  # start-up: 10 filter time constants
        mujoco.mj_step(model, data)
    directions, angles = [], []
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, data)
        direction = wings.flap_direction(data.qvel[None], dofs)[0]
        np.testing.assert_array_equal(direction, np.sign(data.qvel[dofs]))
        directions.append(direction)
        angles.append(data.qpos[flap].copy())
    directions, angles = np.array(directions), np.array(angles)
    for w in range(len(WINGS)):
        flips = np.flatnonzero(np.diff(directions[:, w]) != 0)
        # two reversals per stroke: 2 f in a second, give or take the window's ends
        assert abs(len(flips) - 2 * f * seconds) <= 1, (WINGS[w], len(flips))
        # each at a stroke's end: the top (+A) when it turns down, the bottom when it turns up
        # (within a step's phase 2 pi f dt of the turn, A sin phi is within A (1 - cos) of +-A)
        near = amplitude * (1 - np.cos(2 * np.pi * f * model.opt.timestep)) + 0.005
        for i in flips:
            turning_down = directions[i + 1, w] < 0
            assert angles[i, w] == pytest.approx(amplitude if turning_down else -amplitude,
                                                 abs=near)


def test_the_documented_command_ranges():
    r = wings.command_ranges(build_model())
    np.testing.assert_array_equal(r, np.broadcast_to([[0, 40], [0, 1.2], [-1.5, 1.5]], (4, 3, 2)))


def test_commands_outside_the_ctrlrange_are_clamped(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    r = wings.command_ranges(model)
    lo, hi = r[..., 0], r[..., 1]
    commands = np.array([[1e3, 10.0, 10.0],  # all above
                         [-5.0, -1.0, -10.0],  # all below
                         [1e3, -1.0, 10.0],
                         [20.0, 0.5, -0.5]])  # inside: passed as is
    expected = np.clip(commands, lo, hi)
    _command(model, data, commands)
    dt = model.opt.timestep
    for _ in range(int(round(0.3 / dt))):  # 30 time constants of the 10 ms A / tau filters
        before = _state(model, data)[:, 0].copy()
        mujoco.mj_step(model, data)
        advance = np.mod(_state(model, data)[:, 0] - before, 2 * np.pi)
        np.testing.assert_allclose(advance, 2 * np.pi * expected[:, 0] * dt, atol=1e-12)
    np.testing.assert_allclose(_state(model, data)[:, 1:], expected[:, 1:], atol=1e-9)
    assert np.isfinite(data.qpos).all()
    # the flap angle stays within the clamped amplitude (+ the servo's small error)
    flap = np.array([model.joint(f"{w}_flap").qposadr[0] for w in WINGS])
    assert (np.abs(data.qpos[flap]) <= expected[:, 1] + 0.02).all()


def test_constant_controller_shape():
    m = build_model()
    c = wings.constant(m, 30.0, 1.0, 1.4)
    out = c(np.zeros((5, 9)))
    assert out.shape == (5, 4, 3)
    np.testing.assert_array_equal(out[3, 2], [30.0, 1.0, 1.4])


def test_the_held_twist_law_holds_the_command_as_the_twist_angle():
    # twist_law "held": the twist target is the filtered tau itself, whatever the stroke (the
    # flap as before); random commands every 10 ms are tracked to round-off in flight
    model = build_model(ModelConfig(twist_law="held", air=SEED_AIR))
    worst, _ = _tracking_error(model, 5, 30, lambda s: s[:, 2])
    assert worst < 1e-9, worst


def test_a_held_twist_rows_no_lift(model):
    # a twist held through the stroke makes the up- and downstroke mirror images in time (as a
    # flat stroke): no mean vertical force, while the rowing law's feathering lifts the weight
    held = build_model(ModelConfig(twist_law="held", air=SEED_AIR))
    top = wings.command_ranges(held)[0, :, 1]
    fz = _held_stroke(held, np.array([top[0], top[1], TWIST]), strokes=10)
    w = weight(held)
    assert abs(fz.mean()) < 1e-3 * w, fz.mean() / w  # (the closed form: 0)
    assert _held_stroke(model, np.array([top[0], top[1], TWIST]), strokes=2).mean() > 1.5 * w


def test_configured_command_ranges_are_the_models_and_clamp_the_commands():
    m = build_model(ModelConfig(frequency_range=(0.0, 20.0), amplitude_range=(0.0, 1.5708),
                                twist_range=(-0.5, 0.5)))
    np.testing.assert_array_equal(wings.command_ranges(m), np.broadcast_to(
        [[0, 20], [0, 1.5708], [-0.5, 0.5]], (4, 3, 2)))
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, 0)
    _command(m, data, [40.0, 1.5, 1.4])  # the MJCF's tops: above the configured frequency, twist
    for _ in range(int(round(0.3 / m.opt.timestep))):
        before = _state(m, data)[:, 0].copy()
        mujoco.mj_step(m, data)
    advance = np.mod(_state(m, data)[:, 0] - before, 2 * np.pi)
    np.testing.assert_allclose(advance, 2 * np.pi * 20.0 * m.opt.timestep, atol=1e-12)
    np.testing.assert_allclose(_state(m, data)[:, 1:], [[1.5, 0.5]] * 4, atol=1e-9)
    # the default leaves the MJCF as written (the seed's presets: the same model)
    from tombo.model import SCENE_XML

    written = mujoco.MjSpec.from_file(str(SCENE_XML)).compile()
    assert build_model().actuator_ctrlrange.tobytes() == written.actuator_ctrlrange.tobytes()


@pytest.mark.parametrize("kwargs,match", [
    ({"frequency_range": (10.0, 5.0)}, r"frequency_range must be \[low, high\] with 0 <= low"),
    ({"frequency_range": (0.0, 300.0)}, "high <= 238.7"),  # the servos' 1500 rad/s
    ({"amplitude_range": (-1.0, 1.0)}, "amplitude_range must be"),
    ({"twist_range": (-4.0, 1.0)}, "-3.142 <= low"),
    ({"twist_range": (1.0, 2.0, 3.0)}, "twist_range must be two numbers"),
    ({"flyer": "anax", "twist_law": "held"}, "twist_law is the seed's flyer's"),
    ({"flyer": "anax", "frequency_range": (0.0, 30.0)}, "frequency_range is the seed's flyer's"),
    ({"twist_law": "sine"}, "twist_law must be one of rowing, held"),
])
def test_bad_command_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ModelConfig(**kwargs)


@pytest.mark.parametrize("flyer,law,match", [
    ("seed", "sine", "'twist' must be 'rowing' or 'held', got 'sine'"),
    ("anax", "held", "twist = held needs commands = seed"),
])
def test_the_plugin_refuses_a_twist_law_it_cannot_apply(flyer, law, match):
    from tombo.model import build_spec

    spec = build_spec(ModelConfig(flyer=flyer))
    plugin = {p.name: p for p in spec.plugins}["wings"]
    plugin.config = {**plugin.config, "twist": law}
    with pytest.raises(Exception, match=match):
        mujoco.MjData(spec.compile())
