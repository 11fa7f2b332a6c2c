"""Wind: gust shape, steady wind, Dryden presets and statistics, determinism, validation."""

import math

import numpy as np
import pytest

from tombo import wind
from tombo.wind import Gust, Wind, WindConfig

FT, KN = 0.3048, 1852.0 / 3600.0  # international foot [m], knot [m/s]


def seeds_of(*values):
    return np.array(values, dtype=np.uint64)


def series(cfg, seeds, dt, n):
    w = Wind(cfg, seeds, dt)
    return np.stack([w.next() for _ in range(n)])  # (n, P, 3)


# --- gusts and steady wind -------------------------------------------------------------------

def test_gust_shape():
    peak = np.array([1.0, -2.0, 3.0])
    g = Gust(peak=tuple(peak), start=0.5, duration=0.4)
    for t in (-1.0, 0.0, 0.49, 0.9001, 2.0):
        assert np.array_equal(g.velocity(t), np.zeros(3))
    assert np.allclose(g.velocity(0.5), 0.0, atol=1e-15)
    assert np.allclose(g.velocity(0.9), 0.0, atol=1e-15)
    assert np.allclose(g.velocity(0.7), peak, rtol=1e-14)  # mid-duration: the peak
    for t in (0.55, 0.6, 0.8, 0.87):
        expected = peak / 2 * (1 - math.cos(2 * math.pi * (t - 0.5) / 0.4))
        assert np.allclose(g.velocity(t), expected, rtol=1e-13, atol=1e-15)
    assert np.allclose(g.velocity(0.6), peak / 2)  # a quarter of the way: half the peak


def test_steady_and_gusts_through_wind_at_midpoints():
    steady = (1.5, -0.25, 0.125)
    g1 = Gust(peak=(0.0, 0.0, 2.0), start=0.1, duration=0.2)
    g2 = Gust(peak=(0.5, 0.5, 0.0), start=0.15, duration=0.1)
    dt, n = 0.01, 50
    out = series(WindConfig(steady=steady, gusts=(g1, g2)), seeds_of(1, 2, 3), dt, n)
    assert out.shape == (n, 3, 3) and out.dtype == np.float64
    for k in range(n):
        t = (k + 0.5) * dt  # documented: evaluated at the interval's midpoint
        expected = np.array(steady)
        for g in (g1, g2):
            if g.start <= t <= g.start + g.duration:
                expected = expected + np.array(g.peak) / 2 * (
                    1 - math.cos(2 * math.pi * (t - g.start) / g.duration))
        assert np.allclose(out[k], expected, rtol=1e-14, atol=1e-15)
    assert np.array_equal(out[0], np.broadcast_to(steady, (3, 3)))  # steady exactly
    assert np.array_equal(out[-1], np.broadcast_to(steady, (3, 3)))


def test_still():
    s = seeds_of(7)
    assert Wind(WindConfig(), s, 0.01).still
    assert np.array_equal(Wind(WindConfig(), s, 0.01).next(), np.zeros((1, 3)))
    assert not Wind(WindConfig(steady=(0.0, 0.1, 0.0)), s, 0.01).still
    assert not Wind(WindConfig(turbulence="light"), s, 0.01).still
    assert not Wind(WindConfig(gusts=(Gust(peak=(0, 0, 1)),)), s, 0.01).still


# --- presets ----------------------------------------------------------------------------------

# MIL-F-8785C's low-altitude Dryden levels are set by the wind at 20 ft, W20: 15, 30 and 45
# knots (1 kn = 1852 m / 3600 s); the values at 10 m as /work/shared/REFERENCE.md quotes them
# (sigma_w = 0.1 W20: light 0.77, moderate 1.54, severe 2.31 m/s; L_w = 10 m, L_u = L_v = 67.4 m,
# sigma_u = sigma_v = 1.89 sigma_w), to their printed digits
REFERENCE_10M = {"light": 0.772, "moderate": 1.543, "severe": 2.315}


@pytest.mark.parametrize("name", sorted(REFERENCE_10M))
def test_presets_at_10_m_against_the_reference(name):
    sigma, length = wind.dryden_parameters(name, 10.0)
    assert sigma[2] == pytest.approx(REFERENCE_10M[name], abs=5e-4)
    assert sigma[2] == pytest.approx(0.1 * {"light": 15, "moderate": 30, "severe": 45}[name]
                                     * 0.514444, rel=1e-6)  # 0.1 W20, 1 kn = 0.514444 m/s
    assert sigma[0] == sigma[1] == pytest.approx(1.89 * sigma[2], rel=3e-3)
    assert length[0] == length[1] == pytest.approx(67.4, abs=0.05)
    assert length[2] == pytest.approx(10.0, rel=1e-12)


@pytest.mark.parametrize("name", sorted(REFERENCE_10M))
def test_presets_become_isotropic_at_the_low_altitude_limit(name):
    """At 1000 ft the low-altitude model meets the isotropic medium-altitude one
    (MIL-HDBK-1797: sigma_u = sigma_v = sigma_w, L_u = L_v = L_w = 1000 ft); below it the
    horizontal scales are larger and sigma_w and L_w = h do not depend on the level."""
    h = 1000.0 * FT * (1.0 - 1e-12)
    sigma, length = wind.dryden_parameters(name, h)
    np.testing.assert_allclose(sigma, sigma[2], rtol=1e-9)
    np.testing.assert_allclose(length, h, rtol=1e-9)
    low = [wind.dryden_parameters(name, z) for z in (2.0, 10.0, 100.0)]
    for (s, lengths), z in zip(low, (2.0, 10.0, 100.0), strict=True):
        assert s[2] == sigma[2] and lengths[2] == pytest.approx(z, rel=1e-12)
        assert s[0] == s[1] > s[2] and lengths[0] == lengths[1] > lengths[2]
    ratios = [s[0] / s[2] for s, _ in low]
    assert ratios[0] > ratios[1] > ratios[2] > 1.0  # anisotropy shrinks with height


def test_config_overrides_and_custom():
    cfg = WindConfig(turbulence="moderate", sigma=(0.1, 0.2, 0.3))
    sigma, length = cfg.dryden()
    assert np.array_equal(sigma, [0.1, 0.2, 0.3])
    assert np.allclose(length, wind.dryden_parameters("moderate", 10.0)[1])
    sigma, length = WindConfig(turbulence="custom", sigma=(1, 1, 1), length=(3, 4, 5)).dryden()
    assert np.array_equal(sigma, [1, 1, 1]) and np.array_equal(length, [3, 4, 5])
    assert WindConfig(steady=(3.0, 4.0, 0.0)).airspeed == 5.0
    assert WindConfig(steady=(0.3, 0.4, 0.0)).airspeed == 1.0  # the floor
    assert WindConfig(airspeed_floor=2.0).airspeed == 2.0


# --- the exact discretisation ------------------------------------------------------------------

def _expm(m):
    """Matrix exponential by scaling and squaring of a Taylor series (independent of wind.py)."""
    k = max(0, int(np.ceil(np.log2(max(np.abs(m).sum(), 1e-300)))) + 4)
    a = m / 2**k
    e, term = np.eye(len(m)), np.eye(len(m))
    for i in range(1, 30):
        term = term @ a / i
        e = e + term
    for _ in range(k):
        e = e @ e
    return e


@pytest.mark.parametrize("theta", [1e-3, 0.05, 0.7, 3.0])
def test_second_order_step_against_quadrature(theta):
    a, dt = 1.0, theta  # theta = a dt
    amat = np.array([[0.0, 1.0], [-a * a, -2 * a]])
    b = np.array([0.0, 1.0])
    s = np.linspace(0.0, dt, 2001)
    vals = np.array([np.outer(v, v) for v in (_expm(amat * si) @ b for si in s)])
    h = s[1] - s[0]
    q = h / 3 * (vals[0] + vals[-1] + 4 * vals[1:-1:2].sum(0) + 2 * vals[2:-1:2].sum(0))
    d = np.diag([2 * a**1.5, 2 * a**0.5])  # the scaling to unit stationary covariance
    phi, qs = wind.dryden2_step(theta)
    assert np.allclose(phi, d @ _expm(amat * dt) @ np.linalg.inv(d), rtol=1e-10, atol=1e-14)
    assert np.allclose(qs, d @ q @ d, rtol=1e-7, atol=1e-14)
    # stationarity: the unit covariance is kept, so the output variance stays sigma^2
    assert np.allclose(phi @ phi.T + qs, np.eye(2), atol=1e-14)


@pytest.mark.parametrize("theta", [0.01, 0.3, 1.7])
def test_the_output_map_gives_the_dryden_autocorrelation(theta):
    """wind.Wind's output of the stationary second-order state (unit covariance) has the
    Dryden v, w autocorrelation R(tau) / sigma^2 = (1 - x / 2) exp(-x), x = V tau / L, at every
    lag of m steps: c^T phi^m c (c: the output map of one component, per unit sigma)."""
    w = Wind(WindConfig(turbulence="custom", sigma=(1.0, 2.0, 0.5), length=(1.0, 1.0, 1.0)),
             seeds_of(1), 0.01)
    phi, _ = wind.dryden2_step(theta)
    for comp in (1, 2):
        c = np.array([w._c1[comp], w._c2[comp]]) / w.sigma[comp]
        for m in (0, 1, 3, 10):
            x = m * theta
            assert c @ np.linalg.matrix_power(phi, m) @ c == pytest.approx(
                (1 - x / 2) * math.exp(-x), rel=1e-10, abs=1e-14)


@pytest.mark.parametrize("theta", [1e-9, 1e-6, 1e-3, 1.0, 40.0, 1e3])
def test_second_order_step_stationary_and_positive(theta):
    phi, q = wind.dryden2_step(theta)
    assert np.allclose(phi @ phi.T + q, np.eye(2), atol=1e-14)
    np.linalg.cholesky(q)  # positive definite


# --- turbulence statistics ----------------------------------------------------------------------

def dryden_uv(tau, length, v):
    """Normalised autocorrelations: first order (u), Dryden second order (v, w)."""
    x = v * tau / length
    return np.exp(-x), (1 - x / 2) * np.exp(-x)


def check(estimates, expected, what, nse=4.0):
    """Per-simulation estimates (P,): their mean within nse standard errors of ``expected``."""
    mean = estimates.mean()
    se = estimates.std(ddof=1) / math.sqrt(len(estimates))
    assert abs(mean - expected) < nse * se + 1e-12, (
        f"{what}: {mean:.5f} vs {expected:.5f} (se {se:.5f})")


@pytest.mark.parametrize("steady, floor, length", [
    ((3.0, 4.0, 0.0), 1.0, (0.5, 0.3, 0.2)),  # V = |steady| = 5, u along (0.6, 0.8, 0)
    ((0.0, 0.0, 0.0), 2.0, (0.2, 0.12, 0.08)),  # still air: V = the floor, u along x
])
def test_turbulence_statistics(steady, floor, length):
    sigma = np.array([1.0, 2.0, 0.5])
    dt, n, nsim = 0.01, 2000, 300
    cfg = WindConfig(steady=steady, turbulence="custom", sigma=tuple(sigma), length=length,
                     airspeed_floor=floor)
    v = max(math.hypot(*steady), floor)
    seeds = np.random.SeedSequence(1234).generate_state(nsim, np.uint64)
    out = series(cfg, seeds, dt, n) - np.array(steady)  # (n, P, 3)
    r = math.hypot(steady[0], steady[1])
    eu = np.array([steady[0] / r, steady[1] / r, 0.0]) if r else np.array([1.0, 0.0, 0.0])
    ev = np.array([-eu[1], eu[0], 0.0])
    local = np.stack([out @ eu, out @ ev, out[..., 2]], axis=-1)  # (n, P, 3): u, v, w
    for c, name in enumerate("uvw"):
        y = local[..., c]
        check(y[0] ** 2, sigma[c] ** 2, f"{name} variance at the start")  # stationary start
        check((y ** 2).mean(0), sigma[c] ** 2, f"{name} variance")
        check(y.mean(0), 0.0, f"{name} mean")
        for tl in (0.5, 1.0, 2.0, 3.0):  # lags in units of L / V
            m = int(round(tl * length[c] / v / dt))
            tau = m * dt
            rho = dryden_uv(tau, length[c], v)[0 if c == 0 else 1]
            est = (y[:-m] * y[m:]).mean(0) / sigma[c] ** 2
            check(est, rho, f"{name} autocorrelation at {tau:.3f} s")
    for a, b in ((0, 1), (0, 2), (1, 2)):  # the components are independent
        check((local[..., a] * local[..., b]).mean(0), 0.0, f"cross-correlation {a}{b}")


def test_preset_turbulence_scale():
    """Moderate at 10 m: the world-frame variances are the preset's sigma^2 (u along x)."""
    sigma, _ = wind.dryden_parameters("moderate", 10.0)
    nsim = 2000
    seeds = np.random.SeedSequence(99).generate_state(nsim, np.uint64)
    w = Wind(WindConfig(turbulence="moderate"), seeds, 0.01).next()  # stationary start
    for c in range(3):
        check(w[:, c] ** 2, sigma[c] ** 2, f"component {c}")


# --- determinism ---------------------------------------------------------------------------------

CFG = WindConfig(steady=(0.7, -0.2, 0.0), turbulence="severe",
                 gusts=(Gust(peak=(0.0, 1.0, 0.0), start=0.5, duration=1.0),))


def test_same_seeds_same_series():
    seeds = np.random.SeedSequence(5).generate_state(6, np.uint64)
    a, b = series(CFG, seeds, 0.01, 600), series(CFG, seeds.copy(), 0.01, 600)  # > 2 blocks
    assert np.array_equal(a, b)


def test_series_depends_only_on_own_seed():
    seeds = np.random.SeedSequence(6).generate_state(12, np.uint64)
    small = seeds[[3, 7, 1]]
    perm = np.random.default_rng(0).permutation(12)
    a = series(CFG, small, 0.01, 600)
    b = series(CFG, seeds[perm], 0.01, 600)
    where = {int(s): i for i, s in enumerate(seeds[perm])}
    for j, s in enumerate(small):
        assert np.array_equal(a[:, j], b[:, where[int(s)]])
    single = series(CFG, seeds_of(int(seeds[7])), 0.01, 600)
    assert np.array_equal(single[:, 0], a[:, 1])


def test_different_seeds_differ():
    a = series(CFG, seeds_of(1, 2, 2**64 - 1), 0.01, 50)
    assert not np.allclose(a[:, 0], a[:, 1])
    assert not np.allclose(a[:, 1], a[:, 2])


# --- validation ----------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, field", [
    (dict(turbulence="strong"), "turbulence"),
    (dict(turbulence="custom", sigma=(1.0, -0.1, 1.0)), "sigma"),
    (dict(turbulence="moderate", sigma=(1.0, 1.0, -1.0)), "sigma"),
    (dict(turbulence="custom", sigma=(1.0, 1.0, 1.0), length=(1.0, 0.0, 1.0)), "length"),
    (dict(turbulence="custom"), "sigma"),
    (dict(steady=(0.0, float("nan"), 0.0)), "steady"),
    (dict(steady=(1.0, 2.0)), "steady"),
    (dict(turbulence="light", altitude=400.0), "altitude"),
    (dict(airspeed_floor=0.0), "airspeed_floor"),
    (dict(sigma=(1.0, 1.0, 1.0)), "sigma"),  # sigma without turbulence
])
def test_config_validation(kwargs, field):
    with pytest.raises(ValueError, match=field) as err:
        WindConfig(**kwargs)
    assert "\n" not in str(err.value)
    if field == "turbulence":
        for name in ("none", "light", "moderate", "severe", "custom"):
            assert name in str(err.value)


def test_gust_validation():
    with pytest.raises(ValueError, match="duration"):
        Gust(peak=(0, 0, 1), start=0.0, duration=-1.0)
    with pytest.raises(ValueError, match="peak"):
        Gust(peak=(0, 0, float("inf")))
    with pytest.raises(ValueError, match="dt"):
        Wind(WindConfig(), seeds_of(1), 0.0)
