"""The real-size dragonfly (models/anax) does not explode: random dragonfly commands (a new
draw every control step, anywhere in the command ranges), steady wind and severe Dryden
turbulence, under every integrator tombo.wings supports, with the muscle budget on and off:
every value finite, no MuJoCo warning, and the energy bounded by the physics."""

import mujoco
import numpy as np
import pytest

from tombo import sim, wings
from tombo.model import INTEGRATORS, ModelConfig, build_model
from tombo.wind import WindConfig, dryden_parameters

SECONDS = 4.0
SEEDS = 2


def _random_commands(model, seed):
    lo, hi = wings.command_ranges(model)[..., 0], wings.command_ranges(model)[..., 1]
    rng = np.random.default_rng(seed)
    return lambda obs: lo + rng.random((obs.shape[0], *lo.shape)) * (hi - lo)


@pytest.mark.slow  # (48 s of flight in severe turbulence: make test runs it, test-fast skips it)
@pytest.mark.filterwarnings("ignore::tombo.wind.FrozenFieldWarning")  # a stress, not a wind
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("muscle", ["on", "off"])
def test_random_commands_in_severe_turbulence_stay_finite_and_bounded(integrator, muscle):
    model = build_model(ModelConfig(flyer="anax", integrator=integrator, muscle=muscle))
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    mass = model.body_subtreemass[1]
    top = wings.command_ranges(model)[0, :, 1]
    span = 2 * model.geom_size[model.geom("fore_left").id, 1]
    # the fastest stroke: frequency x (amplitude + offset) x 2 pi, at the tip, plus the pitch
    tip_speed = 2 * np.pi * top[0] * (top[1] + top[2]) * (span + 0.01) + 2 * np.pi * top[0] \
        * 2 * top[3] * 0.0062
    sigma, _ = dryden_parameters("severe", 10.0)
    evaluator = sim.Evaluator(model, SEEDS, threads=2)
    energy = evaluator.batch.bind("energy")
    peak, lowest = np.zeros(SEEDS), np.full(SEEDS, np.inf)

    def watch(t):
        np.maximum(peak, energy[:, 1], out=peak)
        np.minimum(lowest, evaluator.qpos[:, 2], out=lowest)

    wind = WindConfig(steady=(5.0, 0.0, 0.0), turbulence="severe")
    r = evaluator.run(_random_commands(model, 1), SECONDS, seed=3, wind=wind, progress=watch)
    assert not r.failed.any(), [str(f) for f in r.failures]
    assert np.isfinite(evaluator.qpos).all() and np.isfinite(evaluator.qvel).all()
    v_bound = 2 * (5.0 + 6 * np.linalg.norm(sigma) + tip_speed)
    assert (peak < 0.5 * mass * v_bound**2).all(), (peak, 0.5 * mass * v_bound**2)
    assert (r.altitude.max(axis=1) < 10 + v_bound * SECONDS).all()
    assert (lowest > -0.01).all(), lowest  # the floor holds
    assert np.isfinite(r.power[~np.isnan(r.altitude)]).all()
