"""tombo.envs: Gymnasium's checker, the env against sim.Evaluator, the vector env against
single envs, thread counts, rendering and bad input."""

import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="Gymnasium is not installed: pip install "
                          "'tombo[gym]' (make test installs it)")

import tombo.envs  # noqa: E402
from tombo import sim  # noqa: E402
from tombo.config import ConfigError  # noqa: E402
from tombo.envs import FlightVectorEnv  # noqa: E402

# short episodes from a low start, so that flights touch the ground and time out within
# a fraction of a second; turbulence, random drag and start and wind variation, so that every
# random stream (simulation seed, start, wind draws) takes part
VARIED = dict(seconds=0.2, drag="random", turbulence="light", observations="airspeed",
              overrides={"model.start_altitude": 0.14, "start.altitude_jitter": 0.06,
                         "start.tilt": 0.3, "start.speed": 0.5, "wind.random_speed": [0, 2],
                         "wind.random_gust": 1.0, "network.velocity_filter": 0.05})


def actions(rng, n, outputs=12):
    return rng.uniform(-1.0, 1.0, (n, outputs))


@pytest.mark.parametrize("env_id", tombo.envs.IDS)
def test_check_env_passes(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, seconds=0.2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # the only complaint: unbounded observations (velocities, the altitude) are unbounded
    others = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert not others, others
    env.close()


def test_registered_and_make_vec_gives_the_native_vector_env():
    assert tombo.envs.IDS == ["tombo/Hover-v0", "tombo/Station-v0", "tombo/Path-v0"]
    envs = gym.make_vec("tombo/Hover-v0", num_envs=3, seconds=0.1)
    assert isinstance(envs, FlightVectorEnv)
    assert envs.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
    assert envs.flights.ev.batch is not None and envs.flights.num == 3  # one batch of 3
    assert envs.observation_space.shape == (3, 9) and envs.action_space.shape == (3, 12)
    station = gym.make("tombo/Station-v0", observations="station")
    assert station.observation_space.shape == (18,)
    _, _, _, _, info = (station.reset(seed=0), *station.step(np.zeros(12)))[1:]
    assert {"reward_altitude", "reward_position", "reward_upright"} <= set(info)


class Recorder:
    """A controller for Evaluator.run that sends given actions and keeps what it saw."""

    def __init__(self, flights, acts, observations, velocity_filter, offset_filter=0.0):
        self.flights, self.acts, self.seen = flights, acts, []
        self.observations, self.velocity_filter = observations, velocity_filter
        self.offset_filter = offset_filter

    def __call__(self, obs):
        self.seen.append(obs[0].copy())
        return self.flights.commands(self.acts[len(self.seen) - 1][None])


def play(env, obs, acts):
    """Step ``env`` from its first observation ``obs`` under ``acts`` to the episode's end:
    the observations each step was taken from, the rewards, the infos."""
    seen, rewards, infos = [obs], [], []
    for a in acts:
        obs, r, terminated, truncated, info = env.step(a)
        rewards.append(r)
        infos.append(info)
        if terminated or truncated:
            break
        seen.append(obs)
    return seen, rewards, infos


# (turbulence in still air: tombo.wind warns that the frozen field is carried past slowly)
FROZEN = pytest.mark.filterwarnings("ignore:turbulence")


@FROZEN
@pytest.mark.parametrize("start_altitude, seconds", [(10.0, 0.4), (0.25, 0.8)])
def test_env_flies_what_the_evaluator_flies(start_altitude, seconds):
    """The env's observations, altitude and per-step rewards are Evaluator.run's flight under
    the same commands (the same seed, random drag, turbulence, velocity filter); the rewards
    sum to the task's terms over the flight, up to the touch that ends the episode."""
    env = gym.make("tombo/Hover-v0", seconds=seconds, drag="random", turbulence="light",
                   observations="airspeed",
                   overrides={"model.start_altitude": start_altitude,
                              "network.velocity_filter": 0.05}).unwrapped
    acts = actions(np.random.default_rng(1), env.setup.steps)
    obs, info = env.reset(seed=7)
    seen, rewards, terms, altitude = [obs], [], [], []
    for a in acts:
        obs, r, terminated, truncated, info = env.step(a)
        rewards.append(r)
        terms.append([info["reward_altitude"], info["reward_upright"]])
        altitude.append(env.flights.ev.qpos[0, 2])
        if terminated or truncated:
            break
        seen.append(obs)
    ev = sim.Evaluator(env.setup.model, 1, threads=1)
    rec = Recorder(env.flights, acts, "airspeed", 0.05)
    result = ev.run(rec, seconds, seed=7, wind=env.setup.wind, target=env.task.target,
                    stop_on_touch=True)
    n = len(rewards)
    np.testing.assert_array_equal(np.array(seen), np.array(rec.seen)[:n])
    np.testing.assert_array_equal(np.array(altitude), result.altitude[0, :n])
    if start_altitude > 1.0:  # flies the whole episode
        assert truncated and not terminated and n == env.setup.steps
        assert not result.touched[0]
        flown = result
    else:  # the episode ends at the touch; the evaluator's airtime is that step's end
        assert terminated and not truncated and n < env.setup.steps
        assert result.touched[0] and result.airtime[0] == pytest.approx(n * 0.01)
        cut = dict(vars(result))
        cut.update(altitude=result.altitude[:, :n], up_dot=result.up_dot[:, :n],
                   horizontal=result.horizontal[:, :n], time=result.time[:n])
        flown = sim.Result(**cut)
    assert sum(rewards) == pytest.approx(env.task.fitness(flown)[0], rel=1e-12)
    np.testing.assert_allclose(np.sum(terms, axis=0),
                               [v[0] for v in env.task.terms(flown).values()], rtol=1e-12)


@FROZEN
@pytest.mark.parametrize("start_altitude, spin_window", [(10.0, 0.1), (0.03, 0.035)])
def test_env_flies_the_anax_and_charges_the_natural_costs_per_step(start_altitude,
                                                                    spin_window):
    """The dragonfly preset's real-size flyer: 18 actions as its network's 18 outputs, and
    the costs over control steps (smooth commands, turn, spin) charged one step at a time,
    summing over the episode to the task's terms of Evaluator.run's flight; a touch charges
    the steps left (a window of 3.5 control steps rounds as the task rounds it)."""
    still = {"start.altitude_jitter": 0.0, "start.tilt": 0.0, "start.yaw": 0.0,
             "start.speed": 0.0, "start.rate": 0.0, "wind.random_speed": [0.0, 0.0],
             "wind.random_gust": 0.0, "wind.turbulence": "none",
             "model.start_altitude": start_altitude,
             "task.w_spin": 30.0, "task.spin_window": spin_window, "task.spin_scale": 0.5}
    env = gym.make("tombo/Hover-v0", preset="dragonfly", seconds=0.5, drag="random",
                   overrides=still).unwrapped
    assert env.action_space.shape == (18,) and env.setup.outputs == 18
    names = env.setup.action_names
    assert len(names) == 18 and names[0] == "frequency" and names[-1] == "hind_phase"
    assert names[1:5] == ("fore_left_amplitude", "fore_left_offset", "fore_left_attack_down",
                          "fore_left_attack_up")
    acts = actions(np.random.default_rng(2), env.setup.steps, 18)
    _, rewards, infos = play(env, env.reset(seed=5)[0], acts)
    n = len(rewards)
    ev = sim.Evaluator(env.setup.model, 1, threads=1)
    rec = Recorder(env.flights, acts, env.setup.observations, env.setup.velocity_filter)
    result = ev.run(rec, 0.5, seed=5, wind=env.setup.wind, target=env.task.target,
                    stop_on_touch=True)
    landed = start_altitude < 1.0
    assert result.touched[0] == landed and (n < env.setup.steps) == landed
    # the commands sent are the network's mapping of the same places in the ranges
    from tombo.controllers.ann import dragonfly_commands

    lo, hi = env.flights.ranges[..., 0], env.flights.ranges[..., 1]
    expected = dragonfly_commands((acts[:1] + 1.0) / 2, env.flights.ranges)
    np.testing.assert_allclose(result.commands[0, 0], ((expected[0] - lo) / np.where(
        hi > lo, hi - lo, 1.0)), rtol=0, atol=1e-12)
    terms = env.task.terms(result)
    assert list(terms)[-3:] == ["command_rate", "turn", "spin"]
    natural = ("command_rate", "turn", "spin")
    for name, value in terms.items():
        if landed and name not in natural:
            continue  # the episode scores its state up to the touch only (as for Eq. 2)
        got = sum(i[f"reward_{name}"] for i in infos)
        assert got == pytest.approx(value[0], rel=1e-9, abs=1e-9), name
    assert terms["spin"][0] < 0 and terms["command_rate"][0] < 0  # they did cost something
    if landed:  # the steps left after the touch: the whole weights
        left = env.setup.steps - n
        assert infos[-1]["reward_turn"] <= -env.task.w_turn * left
    else:
        assert sum(rewards) == pytest.approx(env.task.fitness(result)[0], rel=1e-12)


@FROZEN
@pytest.mark.parametrize("given", [False, True])
def test_path_env_flies_what_the_evaluator_flies_along_the_path(given, tmp_path):
    """tombo/Path-v0: a random path drawn from the start point (a random start, 10 m up), or
    a given one from a file (low down: the flight lands on it): the observations, with the
    path's point and velocities (now and ahead), are Evaluator.run's flight along the same
    path (tombo.paths.Guide) under the same actions; the per-step rewards (position,
    velocity over a window, the spin cost against the heading rate the path asks) sum to the
    task's terms of that flight, and the info's distances to path_rmse_m."""
    from tombo import paths
    from tombo.tasks.path import path_metrics

    overrides = {"wind.random_speed": [0.0, 0.0], "wind.random_gust": 0.0,
                 "wind.turbulence": "none", "network.observations": "path_ahead",
                 "task.w_velocity": 50.0, "task.velocity_window": 0.1,
                 "task.w_spin": 30.0, "task.spin_window": 0.05, "task.spin_scale": 0.5,
                 "task.w_command_rate": 20.0, "task.path_legs": [0.2, 0.4],
                 "task.path_speed": [0.5, 1.0], "task.path_hover": 0.3,
                 "task.path_stops": True, "task.hold_velocity_scale": 0.2}
    seconds = 0.6 if given else 1.6  # (a random path holds its start for its first second)
    if given:  # and the filtered offsets beside the path's inputs
        overrides["network.offset_filter"] = 0.1
    kwargs = dict(seconds=seconds, drag="random", overrides=overrides)
    if given:
        f = tmp_path / "turn.csv"
        f.write_text("t,x,y,z\n0,0,0,0.1\n0.3,0.3,0,0.1\n0.6,0.3,0.3,0.12\n")
        kwargs["path"] = str(f)
    env = gym.make("tombo/Path-v0", **kwargs).unwrapped
    assert env.observation_space.shape == (27 if given else 24,)
    assert env.setup.steps == round(seconds / 0.01)
    obs, info = env.reset(seed=3)
    path = info["path"]
    assert isinstance(path, paths.FlightPath)
    if given:
        assert path.name.endswith("turn.csv")
    np.testing.assert_array_equal(env.flights.ev.qpos[0, :3], path.start)  # from its start
    start = (env.flights.ev.qpos[:1].copy(), env.flights.ev.qvel[:1].copy())
    acts = actions(np.random.default_rng(4), env.setup.steps, 18)
    seen, rewards, infos = play(env, obs, acts)
    n = len(rewards)
    ev = sim.Evaluator(env.setup.model, 1, threads=1)
    rec = Recorder(env.flights, acts, "path_ahead", env.setup.velocity_filter,
                   env.setup.offset_filter)
    guide = paths.Guide.sample([path], env.setup.control_dt, seconds)
    result = ev.run(rec, seconds, seed=3, wind=env.setup.wind, target=guide, start=start,
                    stop_on_touch=True)
    np.testing.assert_array_equal(np.array(seen), np.array(rec.seen)[:n])
    assert np.abs(np.array(seen)[:, 18:24]).max() > 0.1  # the path moved, and it was seen
    if given:  # the filtered offsets were seen, within the space's bounds
        slow = np.array(seen)[:, 24:]
        assert np.abs(slow).max() > 0.01 and env.observation_space.contains(seen[-1])
    landed = bool(result.touched[0])
    assert landed == given and (n < env.setup.steps) == landed
    terms = env.task.terms(result)
    assert {"position", "velocity", "spin", "command_rate"} <= set(terms)
    assert terms["velocity"][0] > 0 and terms["spin"][0] < 0
    over_steps = ("velocity", "command_rate", "turn", "spin")  # the airborne steps' own
    for name, value in terms.items():
        if landed and name not in over_steps:
            continue  # the episode scores its state up to the touch only
        got = sum(i[f"reward_{name}"] for i in infos)
        assert got == pytest.approx(value[0], rel=1e-9, abs=1e-9), name
    distance = np.array([i["path_distance_m"] for i in infos])
    assert np.sqrt(np.mean(distance**2)) == pytest.approx(
        path_metrics(result)["path_rmse_m"][0], rel=1e-12)
    if not landed:
        assert sum(rewards) == pytest.approx(env.task.fitness(result)[0], rel=1e-12)


def test_path_env_takes_a_path_per_episode_and_refuses_what_follows_none():
    """reset(options={"path": ...}) flies another path that episode (the vector env: one per
    flight); a fixed-point task refuses a path and the path observations, naming the fix."""
    from tombo import paths

    line = paths_line()
    env = gym.make("tombo/Path-v0", seconds=0.05).unwrapped
    _, info = env.reset(seed=0, options={"path": line})
    assert info["path"] is line
    np.testing.assert_array_equal(env.flights.ev.qpos[0, :3], [1.0, 2.0, 10.0])
    _, info = env.reset(seed=0)  # the next episode draws its own again
    assert info["path"] is not line
    np.testing.assert_array_equal(info["path"].start, env.flights.ev.qpos[0, :3])
    envs = gym.make_vec("tombo/Path-v0", num_envs=2, seconds=0.05)
    _, info = envs.reset(seed=0, options={"path": [line, None]})
    assert info["path"][0] is line and info["path"][1] is not line
    _, _, _, _, info = envs.step(np.zeros((2, 18)))
    assert info["_path_distance_m"].all() and np.isfinite(info["path_distance_m"]).all()
    with pytest.raises(ValueError, match="follows no path"):
        gym.make("tombo/Hover-v0").unwrapped.reset(options={"path": line})
    for make in (gym.make, lambda i, **k: gym.make_vec(i, num_envs=2, **k)):
        with pytest.raises(ValueError, match="follows no path"):  # before anything is built
            make("tombo/Hover-v0", path=line)
    forward = gym.make("tombo/Path-v0", task="forward", seconds=1.5,
                       overrides={"task.forward_speed": 0.5}).unwrapped
    _, info = forward.reset(seed=0)  # straight at 0.5 m/s along x from the start
    np.testing.assert_array_equal(info["path"].start, forward.flights.ev.qpos[0, :3])
    np.testing.assert_allclose(forward.flights.plan_velocity[0, :150, :2],
                               np.tile([0.5, 0.0], (150, 1)), atol=1e-12)
    with pytest.raises(ConfigError, match="tombo/Path-v0"):
        gym.make("tombo/Hover-v0", observations="path")
    with pytest.raises(TypeError, match="FlightPath"):
        gym.make("tombo/Path-v0", path=[[0, 0, 0, 10]])
    with pytest.raises(paths.PathError, match="csv or .json"):
        gym.make("tombo/Path-v0", path="flight.txt")


def single_rollout(seed, n_envs, steps, kwargs, env_id="tombo/Hover-v0"):
    """N single envs, reset(seed=seed + i), stepped with the vector env's actions and reset
    (unseeded) on the step after their episode ends, as next-step autoreset does."""
    envs = [gym.make(env_id, **kwargs).unwrapped for _ in range(n_envs)]
    rng = np.random.default_rng(0)
    first = [e.reset(seed=seed + i) for i, e in enumerate(envs)]
    out = {"obs": [np.array([o for o, _ in first])], "reward": [], "done": [], "alt": []}
    pending = [False] * n_envs
    for _ in range(steps):
        a = actions(rng, n_envs, envs[0].setup.outputs)
        row_obs, row_r, row_d, row_alt = [], [], [], []
        for i, e in enumerate(envs):
            if pending[i]:
                o, _ = e.reset()
                r, term, trunc, alt = 0.0, False, False, np.nan
            else:
                o, r, term, trunc, info = e.step(a[i])
                alt = info["reward_altitude"]
            pending[i] = term or trunc
            row_obs.append(o)
            row_r.append(r)
            row_d.append((term, trunc))
            row_alt.append(alt)
        for key, row in zip(("obs", "reward", "done", "alt"), (row_obs, row_r, row_d, row_alt),
                            strict=True):
            out[key].append(np.array(row))
    return {k: np.array(v) for k, v in out.items()}


def vector_rollout(seed, n_envs, steps, kwargs, threads, env_id="tombo/Hover-v0"):
    envs = gym.make_vec(env_id, num_envs=n_envs, threads=threads, **kwargs)
    rng = np.random.default_rng(0)
    obs, _ = envs.reset(seed=seed)
    out = {"obs": [obs], "reward": [], "done": [], "alt": []}
    for _ in range(steps):
        obs, r, term, trunc, info = envs.step(actions(rng, n_envs, envs.setup.outputs))
        out["obs"].append(obs)
        out["reward"].append(r)
        out["done"].append(np.stack([term, trunc], axis=1))
        out["alt"].append(np.where(info["_reward_altitude"], info["reward_altitude"], np.nan))
    return {k: np.array(v) for k, v in out.items()}


# the path task so: each episode's random path drawn after its start and wind, the way to
# its point and the velocity term seen and paid
PATH_VARIED = {**VARIED, "observations": "airspeed_path_ahead",
               "overrides": {**VARIED["overrides"], "task.w_velocity": 50.0,
                             "task.velocity_window": 0.05}}


@FROZEN
@pytest.mark.parametrize("env_id, kwargs", [("tombo/Hover-v0", VARIED),
                                            ("tombo/Path-v0", PATH_VARIED)])
def test_vector_env_is_n_single_envs_at_any_thread_count(env_id, kwargs):
    """Flight i of the vector env, reset(seed=s), is a single env reset(seed=s + i), through
    autoresets (touches and time limits), with random starts, winds, drag and turbulence (and
    random paths); the same at 1 and 2 threads, to the bit."""
    steps = 70
    single = single_rollout(5, 3, steps, kwargs, env_id)
    done = single["done"].any(axis=2)
    assert done.sum() >= 6 and single["done"][..., 0].any() and single["done"][..., 1].any()
    for threads in (1, 2):
        vector = vector_rollout(5, 3, steps, kwargs, threads, env_id)
        for key in single:
            np.testing.assert_array_equal(vector[key], single[key], err_msg=key)


def test_reset_mask_and_seeds_per_flight():
    envs = FlightVectorEnv(3, seconds=0.1, drag="random", threads=1)
    obs, info = envs.reset(seed=[4, None, 9])
    assert info["sim_seed"][0] == sim.individual_seeds(4, 1)[0]
    assert info["sim_seed"][2] == sim.individual_seeds(9, 1)[0]
    a = np.zeros((3, 12))
    for _ in range(4):
        envs.step(a)
    before = envs.flights.ev.qpos.copy()
    obs, info = envs.reset(options={"reset_mask": np.array([False, True, False])})
    assert list(info["_sim_seed"]) == [False, True, False]
    np.testing.assert_array_equal(envs.flights.ev.qpos[[0, 2]], before[[0, 2]])
    assert envs.flights.k.tolist() == [4, 0, 4]


def test_the_offset_filter_starts_afresh_at_each_flights_reset():
    """With an offset filter each flight's filtered offset starts at its offset at its first
    step, at every reset (here of one flight of three, from random starts off the point),
    and the others' go on filtering."""
    envs = FlightVectorEnv(3, "station", seconds=0.5, drag="random", threads=1,
                           observations="airspeed_station",
                           overrides={"network.offset_filter": 0.5, "start.altitude_jitter": 0.5,
                                      "start.yaw": 3.0, "start.speed": 0.3,
                                      "wind.random_speed": [0.0, 0.0], "wind.random_gust": 0.0})
    assert envs.single_observation_space.shape == (21,)

    def raw(obs):  # the offset (forward, left) and the altitude error, unfiltered
        return obs[:, [16, 17, 9]]

    obs, _ = envs.reset(seed=2)
    assert np.abs(raw(obs)).max() > 0.05  # the starts are off the point
    np.testing.assert_allclose(obs[:, 18:], raw(obs), rtol=0, atol=1e-12)
    a = np.zeros((3, 12))
    for _ in range(10):
        obs, *_ = envs.step(a)
    assert np.abs(obs[:, 18:] - raw(obs)).max() > 1e-3  # filtered: lagging the offset
    obs, _ = envs.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_allclose(obs[1, 18:], raw(obs)[1], rtol=0, atol=1e-12)
    for i in (0, 2):
        assert np.abs(obs[i, 18:] - raw(obs)[i]).max() > 1e-3


def test_six_outputs_drive_the_pairs_alike():
    env = gym.make("tombo/Hover-v0", outputs=6).unwrapped
    assert env.action_space.shape == (6,)
    c = env.flights.commands(np.array([[-1, 0, 1, 1, 1, -1]]))[0]
    lo, hi = env.flights.ranges[..., 0], env.flights.ranges[..., 1]
    np.testing.assert_array_equal(c[0], [lo[0, 0], (lo[0, 1] + hi[0, 1]) / 2, hi[0, 2]])
    np.testing.assert_array_equal(c[0], c[1])
    np.testing.assert_array_equal(c[2], [hi[2, 0], hi[2, 1], lo[2, 2]])
    np.testing.assert_array_equal(c[2], c[3])


def test_bad_input_is_named():
    with pytest.raises(ConfigError, match="flyer"):
        gym.make("tombo/Hover-v0", flyer="bumblebee")
    with pytest.raises(ConfigError, match="observations"):
        gym.make("tombo/Hover-v0", observations="eyes")
    with pytest.raises(ConfigError, match="'airspeed_path' reads a moving path"):
        gym.make("tombo/Station-v0", preset="station", observations="airspeed_path")
    with pytest.raises(ConfigError, match="unknown config key"):
        gym.make("tombo/Hover-v0", overrides={"task.tolerence": 0.3})
    env = gym.make("tombo/Hover-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be \(1, 12\)"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(12, np.nan))


@pytest.mark.slow  # (draws with OpenGL: make test runs it, make test-fast skips it)
def test_render_rgb_array():
    from tombo.export.gl import GLUnavailable

    env = gym.make("tombo/Hover-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    env.step(np.zeros(12))
    try:
        frame = env.render()
    except GLUnavailable as e:
        pytest.skip(f"no OpenGL here: {e}")
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a scene, not a blank frame
    env.close()
    envs = FlightVectorEnv(2, render_mode="rgb_array", width=32, height=24, threads=1)
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and all(f.shape == (24, 32, 3) for f in frames)
    envs.close()


def test_render_draws_the_path_followed():
    """tombo/Path-v0's frames show the path followed in tombo fly's colours; a hover's none."""
    from tombo.export import video
    from tombo.export.gl import GLUnavailable

    def planned_pixels(env_id, **kwargs):
        env = gym.make(env_id, render_mode="rgb_array", width=64, height=48, **kwargs)
        env.reset(seed=0)
        env.step(np.zeros(18))
        try:
            frame = env.render().astype(float)
        except GLUnavailable as e:
            pytest.skip(f"no OpenGL here: {e}")
        finally:
            env.close()
        return sum(int((np.abs(frame - np.array(rgba[:3]) * 255).max(axis=2) < 25).sum())
                   for rgba in video.PLANNED_COLORS)

    eight = Path(__file__).resolve().parents[1] / "examples" / "eight.csv"
    assert planned_pixels("tombo/Path-v0", path=eight) > 50
    assert planned_pixels("tombo/Hover-v0", preset="dragonfly") < 10


def test_bench_reports_the_vector_env_beside_the_open_loop():
    from tombo import bench

    r = bench.run(population=3, seconds=0.05, repeats=1, threads=1)
    assert r["vector_env_sim_steps_per_s"] > 0 and len(r["times_s"]["vector"]) == 1
    assert r["vector_env_ratio"] == pytest.approx(
        r["vector_env_sim_steps_per_s"] / r["open_loop_sim_steps_per_s"])
    assert "(e) Gymnasium vector env" in bench.format_report(r)


@pytest.mark.parametrize("task", ["hover", "path"])
def test_every_flight_ending_at_once_resets_them_all_next_step(task):
    kwargs = {"task": "path", "preset": "pilot", "path": paths_line()} if task == "path" else {}
    envs = FlightVectorEnv(2, seconds=0.02, threads=1, **kwargs)
    first, _ = envs.reset(seed=1)
    a = np.zeros((2, envs.setup.outputs))
    for _ in range(2):
        obs, reward, term, trunc, info = envs.step(a)
    assert trunc.all() and not term.any()
    obs, reward, term, trunc, info = envs.step(a)  # nothing flies: both reset, unseeded
    assert not (term | trunc).any() and (reward == 0).all() and info["_sim_seed"].all()
    assert not info["_time"].any() and envs.flights.k.tolist() == [0, 0]
    # the start keyframe (without start variation), or the given path's start
    np.testing.assert_array_equal(obs, first)


def paths_line():
    from tombo import paths

    return paths.FlightPath(np.array([0.0, 1.0]), np.array([[1.0, 2.0, 10.0],
                                                           [2.0, 2.0, 10.0]]), "line")


def test_documented_command_ranges_are_the_envs():
    env = gym.make("tombo/Hover-v0").unwrapped
    doc = tombo.envs.HoverEnv.__doc__
    lo, hi = env.flights.ranges[0, :, 0], env.flights.ranges[0, :, 1]
    for name, a, b, unit in zip(("frequency", "amplitude", "twist"), lo, hi,
                                ("Hz", "rad", "rad"), strict=True):
        assert f"| {name:<16} | {a:g} .. {b:g} {unit}" in doc
    c = env.flights.commands(np.array([[-1.0, 0.0, 1.0] * 4]))[0, 0]
    np.testing.assert_array_equal(c, [lo[0], (lo[1] + hi[1]) / 2, hi[2]])
