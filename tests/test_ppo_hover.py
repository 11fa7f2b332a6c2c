"""examples/ppo_hover.py: its hand-written gradients against finite differences, and a run on a
tiny budget that writes the curve, the policy and the test flights."""

import csv
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="Gymnasium is not installed: pip install "
                    "'tombo[gym]' (make test installs it)")

SCRIPT = Path(__file__).parent.parent / "examples" / "ppo_hover.py"


@pytest.fixture(scope="module")
def ppo():
    spec = importlib.util.spec_from_file_location("ppo_hover", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_gradients_match_finite_differences(ppo):
    rng = np.random.default_rng(3)
    agent = ppo.Agent(5, 6, rng, mean0=rng.uniform(-0.5, 0.5, 6))
    for p in agent.params:  # larger weights than the init, so that every layer matters
        p += rng.normal(0.0, 0.3, p.shape)
    x, a = rng.normal(size=(16, 5)), rng.normal(size=(16, 6))
    mean = agent.actor.forward(x)[0]
    # old log-probabilities around the current ones: some ratios inside the clip, some out
    old = ppo.log_prob(a, mean, agent.log_std) + rng.normal(0.0, 0.4, 16)
    adv, ret = rng.normal(size=16), rng.normal(size=16)

    def loss():
        return agent.loss_and_grads(x, a, old, adv, ret, 0.2, 0.5)[0]

    _, grads, stats = agent.loss_and_grads(x, a, old, adv, ret, 0.2, 0.5)
    assert 0.1 < stats["clipfrac"] < 0.9
    h = 1e-6
    for p, g in zip(agent.params, grads, strict=True):
        for j in rng.choice(p.size, min(6, p.size), replace=False):
            at = np.unravel_index(j, p.shape)
            keep = p[at]
            p[at] = keep + h
            up = loss()
            p[at] = keep - h
            down = loss()
            p[at] = keep
            assert g[at] == pytest.approx((up - down) / (2 * h), rel=1e-4, abs=1e-7)


def test_running_mean_std_is_the_whole_sample_s(ppo):
    rng = np.random.default_rng(0)
    data = rng.normal(3.0, 2.0, (300, 4))
    rms = ppo.RunningMeanStd((4,))
    for chunk in np.split(data, [7, 100, 101, 250]):
        rms.update(chunk)
    np.testing.assert_allclose(rms.mean, data.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(rms.var, data.var(axis=0), rtol=1e-5)


@pytest.mark.slow  # (the example end to end: make test runs it, make test-fast skips it)
def test_tiny_run_writes_curve_policy_and_test_flights(ppo, tmp_path):
    out = tmp_path / "ppo"
    # 3 updates planned (the learning rate annealed over them), stopped after 2
    args = ["--out", str(out), "--total-steps", "96", "--stop-after", "2", "--num-envs", "2",
            "--num-steps", "16", "--minibatches", "4", "--epochs", "2", "--eval-every", "1",
            "--eval-flights", "2",
            "--test-duration", "0.2", "--test-flights", "2", "--threads", "1", "--quiet",
            "--set", "episode.seconds=0.1"]
    assert ppo.main(args) == 0
    rows = list(csv.DictReader(open(out / "curve.csv")))
    assert [int(r["update"]) for r in rows] == [1, 2]
    # per flight 32 slots, less the autoreset step after each of its two 0.1 s episodes
    assert int(rows[-1]["env_steps"]) == 2 * (32 - 2)
    assert float(rows[0]["episode_return"]) > 0 and float(rows[0]["episode_seconds"]) == 0.1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["updates"] == 2 and summary["updates_planned"] == 3
    assert summary["stopped_early"] and summary["best"]["update"] in (1, 2)
    assert summary["best"]["eval_fitness"] == pytest.approx(
        max(float(r["eval_fitness"]) for r in rows), rel=1e-5)
    assert (out / "policy_best.npz").exists()
    assert summary["test"]["flights"] == 2 and len(summary["test"]["per_flight"]["airtime_s"]) == 2
    with np.load(out / "policy.npz", allow_pickle=False) as z:
        assert z["actor_0"].shape == (16, ppo.HIDDEN) and z["log_std"].shape == (12,)
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return
    assert (out / "curve.png").stat().st_size > 1000
    with pytest.raises(SystemExit):  # the run is there: not overwritten
        ppo.parse(args)


@pytest.mark.slow  # (the example end to end, and a training)
def test_replot_compares_with_a_cmaes_run_at_equal_simulated_time(ppo, tmp_path):
    import tombo
    from tombo import config as cfg

    run = tmp_path / "cma"
    tombo.train(cfg.load(preset="paper-12", overrides={
        "optimizer": "cmaes", "generations": 3, "population": 4, "episode.seconds": 0.1,
        "network.observations": "velocity"}), run)
    out = tmp_path / "ppo"
    common = ["--out", str(out), "--test-duration", "0.2", "--test-flights", "2",
              "--threads", "1", "--quiet"]
    ppo.main([*common, "--total-steps", "64", "--num-envs", "2", "--num-steps", "16",
              "--minibatches", "4", "--epochs", "1", "--eval-flights", "1",
              "--set", "episode.seconds=0.1"])
    assert ppo.main([*common, "--replot", "--compare", str(run)]) == 0
    both = json.loads((out / "comparison.json").read_text())
    # PPO flew 60 steps, 0.6 s; a generation budgets 4 x 0.1 s: the checkpoint of generation 1
    assert both["cmaes"]["generation"] == 1 and both["cmaes"]["sim_seconds"] == 0.4
    assert len(both["cmaes"]["test"]["per_episode"]["airtime_s"]) == 2
    assert (out / "cmaes_equal_time.npz").exists()


def test_bad_settings_are_named_before_anything_is_written(ppo, tmp_path, capsys):
    out = tmp_path / "ppo"
    assert ppo.main(["--out", str(out), "--set", "task.tolerence=0.3"]) == 2
    assert "unknown config key 'task.tolerence'" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(SystemExit):
        ppo.parse(["--out", str(out), "--compare", str(tmp_path)])
