"""The ideal horizontal keeper (tombo.probes.ideal_track) against closed forms."""

import numpy as np
import pytest

from tombo import sim
from tombo.probes import horizontal_wind, ideal_track
from tombo.wind import WindConfig

DT = 0.025


def test_a_wind_within_the_airspeed_is_cancelled_exactly():
    t = np.arange(4000) * DT
    w = np.stack([2.0 + 0.5 * np.sin(t), 0.8 * np.cos(0.3 * t)], axis=1)[:, None, :]
    rms, peak = ideal_track(w, DT, airspeed=3.0)  # |w| <= 2.64 < 3 throughout
    assert rms[0] < 1e-12 and peak[0] < 1e-12


def test_a_steady_wind_faster_than_the_airspeed_carries_it_off_at_the_difference():
    # 3.4 m/s against 3 m/s: 0.4 m/s downwind, 0.01 m a step, the flyer heading straight upwind
    w = np.tile([[[-3.4, 0.0]]], (1200, 2, 1))
    w[:, 1] = [0.0, 3.4]  # the same across: the distance does not depend on the direction
    rms, peak = ideal_track(w, DT, airspeed=3.0)
    j = np.arange(1, 1201)
    assert rms == pytest.approx(0.4 * DT * np.sqrt(np.mean(j ** 2.0)), rel=1e-9)
    assert peak == pytest.approx(0.4 * DT * 1200, rel=1e-9)


def test_a_target_faster_than_the_airspeed_is_followed_at_the_airspeed():
    # still air, the target moving at 2 m/s along y, the flyer's top airspeed 1.5 m/s: it lags
    # by 0.5 m/s x t; with the target at 1 m/s it stays on it
    steps = 800
    w = np.zeros((steps, 1, 2))
    s = np.arange(steps + 1) * DT
    fast = np.stack([np.zeros_like(s), 2.0 * s], axis=1)
    rms, peak = ideal_track(w, DT, 1.5, target=fast)
    j = np.arange(1, steps + 1)
    assert rms[0] == pytest.approx(0.5 * DT * np.sqrt(np.mean(j ** 2.0)), rel=1e-9)
    assert peak[0] == pytest.approx(0.5 * DT * steps, rel=1e-9)
    rms, _ = ideal_track(w, DT, 1.5, target=fast / 2)
    assert rms[0] < 1e-12
    with pytest.raises(ValueError, match="target"):
        ideal_track(w, DT, 1.5, target=fast[:-1])
    # aimed at a point 2 m off, in still air: it reaches it within one step and stays, so its
    # distance to the reference (the origin) is 2 m at every step end
    off = np.tile([[2.0, 0.0]], (steps + 1, 1))
    off[0] = 0.0
    rms, peak = ideal_track(w, DT, 1e3, target=off, reference=np.zeros((steps + 1, 2)))
    assert rms[0] == pytest.approx(2.0) and peak[0] == pytest.approx(2.0)


def test_the_horizontal_wind_is_the_flights_own_series():
    # the steady wind plus the wind-speed turbulence of MIL-F-8785C at 10 m: sigma_u 0.189 V
    wind = WindConfig(steady=(-3.0, 0.0, 0.0), turbulence="wind")
    w = horizontal_wind(wind, 300.0, sim.individual_seeds(3, 60), DT)
    assert w.shape == (12000, 60, 2)
    assert w[..., 0].mean() == pytest.approx(-3.0, abs=0.15)
    assert 0.4 < w[..., 0].std() < 0.7  # 0.567 m/s; the u component's 22 s time constant
    assert horizontal_wind(wind, 1.0, sim.individual_seeds(3, 60), DT)[:, 5] == \
        pytest.approx(w[:40, 5])
