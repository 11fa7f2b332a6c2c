"""The Ray backend against a real local Ray instance (2 CPUs, loopback): bit-identical to the
local batch, in training too, and reachable by address from another process. Those tests start
Ray (seconds): slow, run by make test; the slicing is a fast test and needs no Ray."""

import json
import socket
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from tombo import config as cfg
from tombo import runs, sim, wings
from tombo.backends.ray import RayEvaluator, slices, start_local
from tombo.controllers.ann import MLP
from tombo.train import train

WINDY = {"air.mode": "random", "wind.turbulence": "moderate", "population": 7}
SECONDS = 0.3


@pytest.fixture(scope="module")
def ray():
    """The ray module (imported here: collecting this file imports no Ray)."""
    return pytest.importorskip("ray")


@pytest.fixture(scope="module")
def cluster(ray):
    """One Ray instance for the module (its start-up takes seconds): its address."""
    if ray.is_initialized():
        pytest.skip("Ray is already initialised in this process")
    address = start_local(num_cpus=2)
    yield address
    ray.shutdown()


@pytest.fixture(scope="module")
def windy():
    config = cfg.load(overrides=WINDY)
    from tombo.model import build_model

    model = build_model(cfg.model_config(config))
    controller = MLP.random(7, np.random.default_rng(11), wings.command_ranges(model))
    controller.w1[5] = np.nan  # individual 5 commands NaN: it fails, in the second slice
    local = sim.Evaluator(model, 7).run(controller, SECONDS, seed=3,
                                        wind=cfg.wind_config(config), record=[4, 6],
                                        stop_on_touch=True)
    return config, controller, local


def _assert_same(a: sim.Result, b: sim.Result) -> None:
    for key in ("time", "altitude", "up_dot", "airtime", "touched", "failed", "seeds"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert [(f.index, f.time, f.message) for f in a.failures] == \
        [(f.index, f.time, f.message) for f in b.failures]


def test_slices_are_contiguous_and_even():
    assert slices(7, 2) == [(0, 4), (4, 7)]
    assert slices(6, 4) == [(0, 2), (2, 4), (4, 5), (5, 6)]
    assert slices(3, 3) == [(0, 1), (1, 2), (2, 3)]
    with pytest.raises(ValueError, match="workers"):
        slices(3, 4)


@pytest.mark.slow
def test_local_instance_listens_on_loopback_only(cluster, ray):
    assert cluster.startswith("127.0.0.1:")
    nodes = [n for n in ray.nodes() if n["Alive"]]
    assert [n["NodeManagerAddress"] for n in nodes] == ["127.0.0.1"]
    try:  # the host's outward address, if it has one (a UDP connect sends nothing)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))
            outward = s.getsockname()[0]
    except OSError:
        outward = None
    if outward is None or outward.startswith("127."):
        pytest.skip("no non-loopback interface to probe")
    ports = [int(cluster.rsplit(":", 1)[1]), nodes[0]["NodeManagerPort"],
             nodes[0]["ObjectManagerPort"]]
    for port in ports:
        with socket.socket() as s:
            s.settimeout(2.0)
            assert s.connect_ex((outward, port)) != 0, f"port {port} is reachable on {outward}"


@pytest.mark.slow
def test_population_in_slices_matches_the_local_batch(cluster, windy, ray):
    config, controller, local = windy
    assert local.failed[5] and local.failed.sum() == 1
    times = []
    with RayEvaluator(config, 7, workers=2) as ev:
        assert (ev.population, ev.workers, ev.slices) == (7, 2, [(0, 4), (4, 7)])
        assert not ev.started and ev.control_dt == 0.01
        result = ev.run(controller, SECONDS, seed=3, wind=cfg.wind_config(config),
                        record=[4, 6], stop_on_touch=True, progress=times.append)
        _assert_same(result, local)
        assert sorted(result.trajectories) == [4, 6]
        for i in (4, 6):
            np.testing.assert_array_equal(result.trajectories[i].qpos, local.trajectories[i].qpos)
            assert result.trajectories[i].meta == local.trajectories[i].meta
        assert times and times[-1] == pytest.approx(SECONDS) and times == sorted(times)
        with pytest.raises(TypeError, match="MLP"):
            ev.run(wings.constant(ev.model, 30, 1.0, 1.4), SECONDS)
        with pytest.raises(ValueError, match="7"):
            ev.run(MLP.random(3, np.random.default_rng(0), wings.command_ranges(ev.model)), 0.1)
    assert ray.is_initialized()  # the fixture's instance: not this evaluator's to shut down
    with pytest.raises(RuntimeError, match="closed"):
        ev.run(controller, SECONDS)


@pytest.mark.slow
def test_training_on_ray_matches_local_training(cluster, tmp_path):
    tiny = {"generations": 2, "population": 6, "episode.seconds": 0.2}
    local = train(cfg.load(overrides=tiny), tmp_path / "l")
    remote = train(cfg.load(overrides={**tiny, "backend": "ray"}), tmp_path / "r")
    columns = [k for k in runs.METRICS if k != "wall_s"]
    m_local, m_remote = runs.read_metrics(local.run), runs.read_metrics(remote.run)
    for k in columns:
        np.testing.assert_array_equal(m_local[k], m_remote[k], err_msg=k)
    np.testing.assert_array_equal(local.best_genome, remote.best_genome)
    assert local.best_fitness == remote.best_fitness


@pytest.mark.slow
def test_another_process_connects_by_address(cluster, windy, tmp_path, ray):
    config, controller, local = windy
    np.savez(tmp_path / "net.npz", w1=controller.w1, b1=controller.b1, w2=controller.w2,
             b2=controller.b2, ranges=controller.ranges)
    script = textwrap.dedent(f"""
        import json, sys
        import numpy as np
        import ray
        from tombo import config as cfg
        from tombo.backends.ray import RayEvaluator
        from tombo.controllers.ann import MLP, NetworkSpec

        config = cfg.load(overrides=json.loads(sys.argv[2]))
        net = np.load(sys.argv[3])
        controller = MLP(NetworkSpec(), *(net[k] for k in ("w1", "b1", "w2", "b2", "ranges")))
        with RayEvaluator(config, 7, address=sys.argv[1]) as ev:
            assert not ev.started and ev.workers == 2, (ev.started, ev.workers)
            r = ev.run(controller, {SECONDS}, seed=3, wind=cfg.wind_config(config),
                       stop_on_touch=True)
        assert not ray.is_initialized()
        np.savez(sys.argv[4], altitude=r.altitude, up_dot=r.up_dot, airtime=r.airtime,
                 failed=r.failed, touched=r.touched)
    """)
    out = tmp_path / "result.npz"
    done = subprocess.run([sys.executable, "-c", script, cluster, json.dumps(WINDY),
                           str(tmp_path / "net.npz"), str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    with np.load(out) as r:
        for key in ("altitude", "up_dot", "airtime", "failed", "touched"):
            np.testing.assert_array_equal(r[key], getattr(local, key), err_msg=key)
    # the cluster outlives the other process's evaluator
    assert ray.get(ray.put(41)) == 41 and ray.cluster_resources()["CPU"] == 2
