"""The seed's network: genome layout, activations, output mapping, vectorisation."""

import dataclasses

import numpy as np
import pytest

from tombo import wings
from tombo.controllers.ann import MLP, NetworkSpec, transfer
from tombo.model import build_model


@pytest.fixture(scope="module")
def ranges():
    return wings.command_ranges(build_model())


def test_genome_sizes_are_the_seeds_layers():
    # 9-24-12: 9*24 + 24 + 24*12 + 12; 9-24-6: 9*24 + 24 + 24*6 + 6
    assert NetworkSpec(outputs=12).size == 540
    assert NetworkSpec(outputs=6).size == 390
    with pytest.raises(ValueError, match="12 or 6"):
        NetworkSpec(outputs=8)
    with pytest.raises(ValueError, match="hidden_activation must be 'tanh' or 'logistic'"):
        NetworkSpec(hidden_activation="relu")
    with pytest.raises(ValueError, match="output_activation must be 'logistic' or 'clipped'"):
        NetworkSpec(output_activation="tanh")


HIDDEN = {"tanh": np.tanh, "logistic": lambda a: 1 / (1 + np.exp(-a))}
OUTPUT = {"logistic": HIDDEN["logistic"], "clipped": lambda a: min(max(0.5 + a / 4, 0.0), 1.0)}


@pytest.mark.parametrize("activation,output", [("tanh", "logistic"), ("logistic", "logistic"),
                                               ("tanh", "clipped")])
def test_network_against_a_plain_loop(ranges, activation, output):
    rng = np.random.default_rng(0)
    spec = NetworkSpec(outputs=12, hidden_activation=activation, output_activation=output)
    genomes = rng.normal(size=(5, spec.size))
    obs = rng.uniform(-1, 1, (5, 9))
    obs[:, 4] = rng.uniform(0, 20, 5)
    out = MLP.from_genomes(genomes, spec, ranges)(obs)
    for p in range(5):
        g = genomes[p]
        w1 = g[:216].reshape(9, 24)
        b1 = g[216:240]
        w2 = g[240:528].reshape(24, 12)
        b2 = g[528:]
        x = obs[p].copy()
        x[4] /= 10.0  # altitude scaled: the 10 m target becomes 1
        y = np.array([OUTPUT[output](z) for z in HIDDEN[activation](x @ w1 + b1) @ w2 + b2])
        lo, hi = ranges[..., 0].ravel(), ranges[..., 1].ravel()
        np.testing.assert_allclose(out[p].ravel(), lo + y * (hi - lo), rtol=1e-12, atol=1e-12)


def test_zero_network_commands_mid_range_and_six_outputs_pair_the_wings(ranges):
    spec6 = NetworkSpec(outputs=6)
    genome = np.zeros((1, spec6.size))
    genome[0, -6:] = [50, -50, 0, -50, 50, 0]  # fore: top f, bottom A; hind: bottom f, top A
    out = MLP.from_genomes(genome, spec6, ranges)(np.zeros((1, 9)))[0]
    np.testing.assert_allclose(out[0], out[1])  # fore left = fore right
    np.testing.assert_allclose(out[2], out[3])  # hind left = hind right
    np.testing.assert_allclose(out[0, :2], ranges[0, :2, [1, 0]].diagonal(), atol=1e-12)
    np.testing.assert_allclose(out[2, :2], ranges[2, :2, [0, 1]].diagonal(), atol=1e-12)
    np.testing.assert_allclose(out[:, 2], ranges[:, 2].mean(axis=1))  # zero -> the middle


def test_bad_genome_shape(ranges):
    with pytest.raises(ValueError, match="540"):
        MLP.from_genomes(np.zeros((3, 10)), NetworkSpec(), ranges)


def test_transfer_moves_each_inputs_weights_to_its_name(ranges):
    """A hover network (airspeed, 16 inputs) as a station network (airspeed_station, 18):
    the same commands whatever the two new inputs read; a set lacking an input refuses."""
    rng = np.random.default_rng(3)
    hover = NetworkSpec(observations="airspeed", hidden=7, trim=(30.0, 0.9, 1.2))
    station = NetworkSpec(observations="airspeed_station", hidden=7, trim=(30.0, 0.9, 1.2))
    genome = rng.normal(size=hover.size)
    moved = transfer(genome, hover, station)
    assert moved.shape == (station.size,)
    obs = rng.uniform(-1, 1, (4, 18))
    np.testing.assert_allclose(MLP.from_genomes(moved[None], station, ranges)(obs),
                               MLP.from_genomes(genome[None], hover, ranges)(obs[:, :16]),
                               rtol=1e-12, atol=1e-12)
    w1 = station.unpack(moved[None])[0][0]
    assert not w1[16:].any()  # the new inputs start unheard
    # and back: the station network reads target_forward, which airspeed lacks
    with pytest.raises(ValueError, match="target_forward, target_left"):
        transfer(moved, station, hover)
    with pytest.raises(ValueError, match="forward_airspeed"):  # velocity: ground speed
        transfer(genome, hover, NetworkSpec(observations="velocity", hidden=7,
                                            trim=(30.0, 0.9, 1.2)))
    with pytest.raises(ValueError, match="network hidden is 7, this config's 8"):
        transfer(genome, hover, NetworkSpec(observations="airspeed", hidden=8,
                                            trim=(30.0, 0.9, 1.2)))


def test_transfer_adds_the_filtered_offsets_unheard_and_keeps_their_time_constant(ranges):
    """A station network onto the same set with an offset filter: three more inputs at zero
    weight, the same commands; a filtered network refuses another time constant, or none."""
    rng = np.random.default_rng(5)
    trim = (30.0, 0.9, 1.2)
    plain = NetworkSpec(observations="station", hidden=6, trim=trim)
    slow = NetworkSpec(observations="station", hidden=6, trim=trim, offset_filter=2.0)
    genome = rng.normal(size=plain.size)
    moved = transfer(genome, plain, slow)
    assert moved.shape == (slow.size,) and slow.inputs == 21
    obs = rng.uniform(-1, 1, (4, 21))
    np.testing.assert_allclose(MLP.from_genomes(moved[None], slow, ranges)(obs),
                               MLP.from_genomes(genome[None], plain, ranges)(obs[:, :18]),
                               rtol=1e-12, atol=1e-12)
    assert not slow.unpack(moved[None])[0][0][18:].any()
    with pytest.raises(ValueError, match="network offset_filter is 2.0, this config's 1.0"):
        transfer(moved, slow, dataclasses.replace(slow, offset_filter=1.0))
    with pytest.raises(ValueError, match="network offset_filter is 2.0, this config's 0.0"):
        transfer(moved, slow, plain)


def test_transfer_onto_no_altitude_folds_the_altitude_into_the_biases(ranges):
    """A hover network onto altitude_scale 0 commands at any altitude what the hover network
    commands at the altitude it learnt (10 m): the same there, blind to the altitude
    elsewhere; without that altitude it is refused, and a scale other than 0 still is."""
    rng = np.random.default_rng(7)
    trim = (30.0, 0.9, 1.2)
    hover = NetworkSpec(observations="airspeed", hidden=6, trim=trim)
    blind = NetworkSpec(observations="airspeed_path", hidden=6, trim=trim, altitude_scale=0.0)
    genome = rng.normal(size=hover.size)
    moved = transfer(genome, hover, blind, altitude=10.0)
    old, new = (MLP.from_genomes(g[None], spec, ranges)
                for g, spec in ((genome, hover), (moved, blind)))
    obs = rng.uniform(-1, 1, (5, 21))
    at10 = obs.copy()
    at10[:, 4] = 10.0
    for altitude in (10.0, 16.0, 3.0):
        obs[:, 4] = altitude
        np.testing.assert_allclose(new(obs), old(at10[:, :16]), rtol=1e-12, atol=1e-12)
    obs[:, 4] = 16.0
    assert not np.allclose(old(obs[:, :16]), old(at10[:, :16]))  # the hover's sees it
    assert not blind.unpack(moved[None])[0][0][4].any()
    with pytest.raises(ValueError, match="needs the altitude it learnt"):
        transfer(genome, hover, blind)
    with pytest.raises(ValueError, match="network altitude_scale is 0.1, this config's 0.2"):
        transfer(genome, hover, dataclasses.replace(blind, altitude_scale=0.2), altitude=10.0)
    with pytest.raises(ValueError, match="altitude_scale must be >= 0"):
        NetworkSpec(altitude_scale=-0.1)


def test_steering_reads_the_path_inputs_of_a_path_set_only(ranges):
    """A station set with the three filtered offsets is as wide as a path set: its steering
    feeds no path velocity forward (the filtered offsets are no velocity)."""
    rng = np.random.default_rng(6)
    trim = (30.0, 0.9, 1.2)
    steered = NetworkSpec(observations="station", hidden=5, trim=trim, offset_filter=1.0,
                          steer_gain=0.6, steer_speed=1.0)
    plain = dataclasses.replace(steered, steer_gain=0.0)
    genome = rng.normal(size=(2, steered.size))
    obs = rng.uniform(-1, 1, (2, 21))
    obs[:, 16:18] = [[0.5, 0.0], [0.0, -0.5]]
    shifted = obs.copy()
    shifted[:, 11:13] -= [[0.3, 0.0], [0.0, -0.3]]
    np.testing.assert_allclose(MLP.from_genomes(genome, steered, ranges)(obs),
                               MLP.from_genomes(genome, plain, ranges)(shifted),
                               rtol=1e-12, atol=1e-12)


def test_steering_commands_a_capped_velocity_towards_the_point(ranges):
    """The network reads its velocity less gain x the way back, at most steer_speed: the same
    commands as the unsteered network shown those shifted inputs."""
    rng = np.random.default_rng(4)
    plain = NetworkSpec(observations="airspeed_station", hidden=5, trim=(30.0, 0.9, 1.2))
    steered = NetworkSpec(observations="airspeed_station", hidden=5, trim=(30.0, 0.9, 1.2),
                          steer_gain=0.6, steer_speed=1.0)
    genome = rng.normal(size=(3, plain.size))
    obs = rng.uniform(-1, 1, (3, 18))
    obs[:, 16:18] = [[3.0, 4.0], [0.5, 0.0], [0.0, 0.0]]  # 5 m: capped; 0.5 m: 0.3 m/s; none
    shifted = obs.copy()
    shifted[:, 11:13] -= [[0.6, 0.8], [0.3, 0.0], [0.0, 0.0]]
    np.testing.assert_allclose(MLP.from_genomes(genome, steered, ranges)(obs),
                               MLP.from_genomes(genome, plain, ranges)(shifted),
                               rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="steer_gain steers by the way back"):
        NetworkSpec(observations="airspeed", steer_gain=0.6)
    with pytest.raises(ValueError, match="steer_speed must be >= 0"):
        NetworkSpec(observations="station", steer_gain=0.6, steer_speed=-1.0)


@pytest.mark.parametrize("output", ["logistic", "clipped"])
def test_a_zero_network_with_a_trim_commands_the_trim(ranges, output):
    trim = (30.0, 0.9, 1.2)
    for outputs in (12, 6):
        spec = NetworkSpec(outputs=outputs, trim=trim, output_activation=output)
        out = MLP.from_genomes(np.zeros((1, spec.size)), spec, ranges)(np.zeros((1, 9)))[0]
        np.testing.assert_allclose(out, np.tile(trim, (4, 1)), rtol=1e-12)
