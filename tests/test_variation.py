"""Training under variation: per-flight starts and winds, common random numbers, aggregates,
the curriculum, and per-simulation winds checked against their definitions."""

import numpy as np
import pytest

from tombo import config as cfg
from tombo import variation
from tombo.model import build_model
from tombo.wind import Wind, WindConfig, WindDraws, draw_winds


@pytest.fixture(scope="module")
def model():
    return build_model()


def test_the_seeds_setting_is_unchanged(model):
    config = cfg.load()
    plan = variation.Conditions.draw(config, model, 123, 50)
    assert plan.evaluations == 1 and plan.start is None and plan.wind_draws is None
    from tombo import sim
    np.testing.assert_array_equal(plan.seeds, sim.individual_seeds(123, 50))


def test_every_individual_flies_the_same_k_flights(model):
    config = cfg.load(preset="robust", overrides={"population": 5})
    plan = variation.Conditions.draw(config, model, 7, 5)
    k = config["episode"]["evaluations"]
    assert plan.size == 5 * k
    qpos, qvel = plan.start
    for j in range(k):  # flight j of every individual: one condition
        rows = np.arange(j, 5 * k, k)
        assert (qpos[rows] == qpos[rows[0]]).all() and (plan.seeds[rows] == plan.seeds[j]).all()
        assert (plan.wind_draws.steady[rows] == plan.wind_draws.steady[j]).all()
    assert not np.array_equal(qpos[0], qpos[1])  # the flights differ
    again = variation.Conditions.draw(config, model, 7, 5)
    np.testing.assert_array_equal(again.start[0], qpos)
    other = variation.Conditions.draw(config, model, 8, 5)
    assert not np.array_equal(other.start[0], qpos)


def test_starts_stay_in_their_ranges(model):
    rng = np.random.default_rng(0)
    start = {"altitude_jitter": 1.0, "tilt": 0.3, "yaw": 3.14159, "speed": 0.5, "rate": 1.0,
             "forward": 0.0}
    qpos, qvel = variation.draw_starts(model, rng, 2000, start)
    assert np.abs(qpos[:, 2] - 10.0).max() <= 1.0
    np.testing.assert_allclose(np.linalg.norm(qpos[:, 3:7], axis=1), 1.0, atol=1e-12)
    up_z = 1 - 2 * (qpos[:, 4] ** 2 + qpos[:, 5] ** 2)  # body up . world up
    assert up_z.min() >= np.cos(0.3) ** 2 - 1e-9  # roll, pitch each within 0.3 rad
    assert np.linalg.norm(qvel[:, :3], axis=1).max() <= 0.5
    assert np.abs(qvel[:, 3:6]).max() <= 1.0 and not qvel[:, 6:].any()


def test_a_forward_start_moves_level_along_its_heading(model):
    """start.forward adds that speed along each start's heading (the body's x axis on the
    ground), level, to the random start velocity, and draws nothing: the rest of the start is
    the same as without it."""
    start = {"altitude_jitter": 1.0, "tilt": 0.0, "yaw": 3.14159, "speed": 0.4, "rate": 1.0,
             "forward": 3.0}
    qpos, qvel = variation.draw_starts(model, np.random.default_rng(4), 500, start)
    q = qpos[:, 3:7]  # yaw only: the body's x axis is (cos, sin) of twice the half angle
    heading = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]),
                         1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
    assert np.ptp(heading) > 6.0  # headings all round
    plain, plain_v = variation.draw_starts(model, np.random.default_rng(4), 500,
                                           {**start, "forward": 0.0})
    np.testing.assert_array_equal(plain, qpos)
    np.testing.assert_array_equal(plain_v[:, 2:], qvel[:, 2:])
    assert np.abs(plain_v[:, :2]).max() > 0.1  # the random start velocity, kept beside it
    np.testing.assert_allclose(qvel[:, 0], plain_v[:, 0] + 3.0 * np.cos(heading), atol=1e-12)
    np.testing.assert_allclose(qvel[:, 1], plain_v[:, 1] + 3.0 * np.sin(heading), atol=1e-12)


def test_aggregates():
    plan = variation.Conditions(3, 4, np.zeros(12, np.uint64), None, None)
    f = np.array([1, 2, 3, 4, 10, 10, 10, 10, 5, 6, -np.inf, 8], float)
    config = cfg.load(overrides={"episode.evaluations": 4})
    np.testing.assert_array_equal(variation.aggregate(f, plan, config), [2.5, 10.0, -np.inf])
    config = cfg.load(overrides={"episode.evaluations": 4, "episode.aggregate": "quantile",
                                 "episode.quantile": 0.0})
    np.testing.assert_array_equal(variation.aggregate(f, plan, config), [1.0, 10.0, -np.inf])
    np.testing.assert_array_equal(variation.per_individual(f, plan), [1, 10, -np.inf])


def test_curriculum_is_still_air_then_a_ramp():
    config = cfg.load(preset="robust")
    c = config["curriculum"]
    early = variation.at_generation(config, 0)["wind"]
    assert early["turbulence"] == "none" and early["random_speed"] == [0.0, 0.0]
    mid = variation.at_generation(config, c["wind_from"] + c["ramp_generations"] // 2 - 1)
    f = mid["wind"]["turbulence_scale"]
    assert 0.4 < f < 0.6 and mid["wind"]["random_gust"] == pytest.approx(3.0 * f)
    sigma_mid = cfg.wind_config(mid).dryden()[0]
    np.testing.assert_allclose(sigma_mid, f * cfg.wind_config(config).dryden()[0])
    late = variation.at_generation(config, c["wind_from"] + c["ramp_generations"])
    assert late is config
    assert variation.at_generation(cfg.load(), 0) is not None


def test_curriculum_can_ramp_the_point_in_with_the_wind():
    config = cfg.load(preset="station", overrides={"curriculum.ramp_position": True})
    c, w3 = config["curriculum"], config["task"]["w3"]
    assert cfg.task(variation.at_generation(config, 0)).w3 == 0.0  # still air: hover first
    mid = variation.at_generation(config, c["wind_from"] + c["ramp_generations"] // 2 - 1)
    assert cfg.task(mid).w3 == pytest.approx(w3 * mid["wind"]["turbulence_scale"])
    assert variation.at_generation(config, c["wind_from"] + c["ramp_generations"]) is config
    off = cfg.load(preset="station", overrides={"curriculum.ramp_position": False})
    assert variation.at_generation(off, 0)["task"]["w3"] == w3
    with pytest.raises(cfg.ConfigError, match="ramp_position"):
        cfg.load(overrides={"curriculum.ramp_position": 1})


def test_per_simulation_winds_follow_their_draws():
    rng = np.random.default_rng(1)
    draws = draw_winds(rng, 3, speed=(1.0, 2.0), directions_deg=(90.0, 90.0), gust=3.0,
                       gust_window=(0.2, 0.2), gust_seconds=(1.0, 1.0))
    assert (np.abs(draws.steady[:, 0]) < 1e-12).all() and (draws.steady[:, 1] >= 1.0).all()
    assert (np.linalg.norm(draws.gust_peak, axis=1) <= 3.0).all()
    field = Wind(WindConfig(steady=(0.5, 0.0, 0.0)), np.arange(3, dtype=np.uint64), 0.1, draws)
    values = np.array([field.next() for _ in range(20)])  # midpoints 0.05, 0.15, ...
    t = (np.arange(20) + 0.5) * 0.1
    shape = np.where((t >= 0.2) & (t <= 1.2), 0.5 * (1 - np.cos(2 * np.pi * (t - 0.2))), 0.0)
    expected = (draws.steady + [0.5, 0, 0])[None] + shape[:, None, None] * draws.gust_peak[None]
    np.testing.assert_allclose(values, expected, atol=1e-12)
    with pytest.raises(ValueError, match="simulations"):
        Wind(WindConfig(), np.arange(2, dtype=np.uint64), 0.1, draws)
    with pytest.raises(ValueError, match="gust_duration"):
        WindDraws(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros(1))


def test_random_vertical_wind_is_drawn_after_the_rest():
    kw = dict(speed=(1.0, 2.0), gust=3.0, gust_window=(0.0, 4.0))
    plain = draw_winds(np.random.default_rng(5), 64, **kw)
    up = draw_winds(np.random.default_rng(5), 64, vertical=(-1.5, 0.5), **kw)
    # the horizontal winds and gusts are the ones drawn without it; z is uniform in the range
    np.testing.assert_array_equal(up.steady[:, :2], plain.steady[:, :2])
    np.testing.assert_array_equal(up.gust_peak, plain.gust_peak)
    np.testing.assert_array_equal(up.gust_start, plain.gust_start)
    assert (plain.steady[:, 2] == 0).all()
    z = up.steady[:, 2]
    assert z.min() >= -1.5 and z.max() <= 0.5 and z.min() < -1.0 and z.max() > 0.0
    # the simulations get it, and the curriculum ramps it with the rest of the wind
    field = Wind(WindConfig(), np.arange(64, dtype=np.uint64), 0.01, up)
    np.testing.assert_array_equal(field.next()[:, 2], z)
    config = cfg.load(preset="robust", overrides={"wind.random_vertical": [-1.0, 0.5]})
    c = config["curriculum"]
    mid = variation.at_generation(config, c["wind_from"] + c["ramp_generations"] // 2 - 1)
    f = mid["wind"]["turbulence_scale"]
    assert mid["wind"]["random_vertical"] == pytest.approx([-1.0 * f, 0.5 * f])
    only = cfg.load(overrides={"wind.random_vertical": [-1.0, -1.0]})
    assert variation.varied(only)
    with pytest.raises(cfg.ConfigError, match="random_vertical"):
        cfg.load(overrides={"wind.random_vertical": [0.5, -1.0]})


def test_turbulence_follows_each_simulations_own_wind():
    # two simulations, steady winds along x and along y: each one's turbulence u axis is its own
    draws = WindDraws(np.array([[3.0, 0, 0], [0, 3.0, 0]]), np.zeros((2, 3)), np.zeros(2),
                      np.ones(2))
    config = WindConfig(turbulence="custom", sigma=(1.0, 0.0, 0.0), length=(1.0, 1.0, 1.0))
    field = Wind(config, np.arange(2, dtype=np.uint64), 0.01, draws)
    values = np.array([field.next() for _ in range(2000)]) - draws.steady[None]
    assert np.abs(values[:, 0, 1]).max() < 1e-12 and np.abs(values[:, 1, 0]).max() < 1e-12
    # T = L / V = 1/3 s: 60 time constants in 20 s; the stationary sigma is 1
    assert 0.8 < values[:, 0, 0].std() < 1.2 and 0.8 < values[:, 1, 1].std() < 1.2
