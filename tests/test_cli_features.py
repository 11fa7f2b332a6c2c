"""The command line as a careful user meets it (issue 19): extending and repairing runs, the
one-page server, plot's cache, render's bounded default, command plugins, help defaults."""

from __future__ import annotations

import argparse
import shutil
import sys
import threading
import urllib.error
import urllib.request
from importlib import metadata

import numpy as np
import pytest

from conftest import needs_gl
from tombo import config as cfg
from tombo import runs
from tombo.cli import main
from tombo.train import extensible, train

TINY = {"population": 4, "episode.seconds": 0.2}


def _metrics(run):
    m = runs.read_metrics(run)
    return np.stack([m[k] for k in runs.METRICS if k != "wall_s"], axis=1)


@pytest.fixture(scope="module")
def runs4(tmp_path_factory, tiny_run):
    """A run trained to 4 generations at once, and one trained to 2 (to be extended)."""
    root = tmp_path_factory.mktemp("runs")
    train(cfg.load(overrides={**TINY, "generations": 4}), root / "four")
    assert cfg.load(path=tiny_run / "config.toml") == cfg.load(overrides={**TINY,
                                                                          "generations": 2})
    shutil.copytree(tiny_run, root / "two")
    return root


def test_extending_a_finished_run_is_bit_identical_to_training_it_at_once(runs4, tmp_path,
                                                                          capsys):
    run = tmp_path / "two"
    shutil.copytree(runs4 / "two", run)
    assert main(["train", "--resume", str(run), "--generations", "4", "--quiet"]) == 0
    np.testing.assert_array_equal(_metrics(run), _metrics(runs4 / "four"))
    extended, at_once = runs.load_controller(run), runs.load_controller(runs4 / "four")
    np.testing.assert_array_equal(extended["genome"], at_once["genome"])
    assert cfg.load(path=run / "config.toml")["generations"] == 4
    # best.npz as the run's trained at once, its stored config too (improved after generation
    # 2 or not): every array the same
    assert (extended["config_toml"], extended["generation"]) == \
        (at_once["config_toml"], at_once["generation"])
    assert extended["checksum"] == at_once["checksum"]
    assert "after 4 generations" in capsys.readouterr().out


def test_a_validated_run_is_extended_only_where_its_validations_stay_put():
    base = {"optimizer": "cmaes", "episode.keep": "validated", "episode.validate_every": 2}
    # validated after generations 1, 3, 5 (every 2 from the first, and the last): as in a run
    # of 7 (1, 3, 5, 7)
    saved = cfg.load(overrides={**base, "generations": 5})
    assert extensible(saved, cfg.load(overrides={**base, "generations": 7})) is None
    # a run of 4 validated its last generation (4), off the schedule of a run of 6
    even = cfg.load(overrides={**base, "generations": 4})
    assert "validations" in extensible(even, cfg.load(overrides={**base, "generations": 6}))


def test_resume_from_the_last_good_checkpoint(runs4, tmp_path, capsys):
    run = tmp_path / "four"
    shutil.copytree(runs4 / "four", run)
    last = runs.checkpoint_path(run, 4)
    last.write_bytes(last.read_bytes()[:500])
    assert main(["train", "--resume", str(run), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "gen_000003.npz" in err and "--from-last-good" in err
    assert main(["train", "--resume", str(run), "--from-last-good", "--quiet"]) == 0
    np.testing.assert_array_equal(_metrics(run), _metrics(runs4 / "four"))
    assert (run / "checkpoints" / "gen_000004.npz.corrupt").exists()  # kept, set aside
    assert runs.intact(runs.checkpoint_path(run, 4))


def test_serve_serves_the_page_and_nothing_else(tmp_path):
    from tombo.export.web import make_server

    page = tmp_path / "flight.html"
    page.write_text("<html>the flight</html>")
    (tmp_path / "config.toml").write_text("secret = 1\n")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.toml").write_text("secret = 2\n")
    httpd, url = make_server(page, port=0)
    assert httpd.server_address[0] == "127.0.0.1"
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    base = url.rsplit("/", 1)[0]
    try:
        for path in ("/", "/flight.html", "/flight.html?t=1"):
            with urllib.request.urlopen(base + path, timeout=10) as r:
                assert r.status == 200 and r.read() == page.read_bytes()
        for path in ("/config.toml", "/run/config.toml", "/run/", "/../config.toml",
                     "/%2e%2e/config.toml", "/favicon.ico"):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(base + path, timeout=10)
            assert e.value.code == 404
    finally:
        httpd.shutdown()
        httpd.server_close()


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_plot_keys_its_flight_on_the_controller_and_writes_into_out(runs4, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from tombo.cli.training import cached_flight

    run = tmp_path / "two"
    shutil.copytree(runs4 / "two", run)
    out = tmp_path / "figures"
    assert main(["plot", str(run), "--out", str(out), "--duration", "0.3"]) == 0
    assert "testing" in capsys.readouterr().err
    assert {p.name for p in out.iterdir()} == {"fitness.png", "path.png", "flight.npz"}
    assert not (run / "flight.npz").exists()
    assert cached_flight(out / "flight.npz", runs.load_controller(run), 0.3)
    assert main(["plot", str(run), "--out", str(out), "--duration", "0.3"]) == 0
    assert "testing" not in capsys.readouterr().err  # the same controller: reused
    # another controller in best.npz (as after a resume that improved it): flown again
    shutil.copy(runs4 / "four" / "best.npz", run / "best.npz")
    assert not cached_flight(out / "flight.npz", runs.load_controller(run), 0.3)
    assert main(["plot", str(run), "--out", str(out), "--duration", "0.3"]) == 0
    assert "testing" in capsys.readouterr().err


def _traj(seconds: float, drift: float = 0.0):
    from tombo.trajectory import Trajectory

    t = np.linspace(0.0, seconds, int(seconds * 100) + 1)
    n = len(t)
    pos = np.zeros((n, 1, 3))
    pos[:, 0, 0] = drift * t / max(seconds, 1e-9)
    pos[:, 0, 2] = 10.0
    quat = np.tile([1.0, 0, 0, 0], (n, 1, 1))
    return Trajectory(time=t, qpos=np.zeros((n, 7)), body_names=np.array(["body"]),
                      body_pos=pos, body_quat=quat, geom_body=np.array([0]),
                      geom_type=np.array(["box"]), geom_size=np.array([[0.08, 0.01, 0.01]]),
                      geom_pos=np.zeros((1, 3)), geom_quat=np.array([[1.0, 0, 0, 0]]),
                      geom_rgba=np.ones((1, 4)), model_xml="", meta={"eval_seed": 0})


def test_render_shows_a_short_clip_unless_told():
    from tombo.cli.flights import CLIP_SECONDS, clip

    def args(**kw):
        return argparse.Namespace(**{"start": None, "end": None, "all": False, "seconds": None,
                                     **kw})

    traj = _traj(9.0)
    assert clip(args(), traj)[:2] == (None, CLIP_SECONDS)
    assert "--all" in clip(args(), traj)[2]
    assert clip(args(all=True), traj)[:2] == (None, None)
    assert clip(args(seconds=5.0, start=2.0), traj)[:2] == (2.0, 7.0)
    assert clip(args(seconds=50.0), traj)[:2] == (None, 9.0)
    assert clip(args(end=4.0), traj)[:2] == (None, 4.0)
    assert clip(args(), _traj(2.0))[:2] == (None, None)  # shorter than the clip: all of it


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_render_announces_its_work_and_previews(tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    needs_gl()
    from tombo.trajectory import Trajectory

    flight = tmp_path / "f.npz"
    assert main(["simulate", "--population", "1", "--seconds", "0.3", "--quiet",
                 "--save-trajectory", str(flight)]) == 0
    assert capsys.readouterr().err == ""  # --quiet: no progress bar
    assert Trajectory.load(flight).meta["simulate_seed"] == 0
    out = tmp_path / "p.mp4"
    assert main(["render", str(flight), "-o", str(out), "--preview"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines()
             if not line.startswith("tombo: note:")]  # (the preview's aliasing)
    # the preview: 320x240 in real time; the 0.3 s flight is shorter than the clip; the frames
    # and the estimate (from a probe frame) said before the work (the progress bar) starts
    assert lines[0] == ("tombo render: 10 frames of 320x240, a 0.3 s video at 30 fps and speed "
                        "1 (the whole 0.3 s flight)")
    assert lines[1].startswith("tombo render: about ") and lines[1].endswith(" s)")
    assert "for 10 frames (estimated from a one-frame probe, which took " in lines[1]
    assert lines[2].startswith("render [") and lines[-1].startswith("render [#####")
    assert out.stat().st_size > 0


def test_the_side_camera_keeps_the_dragonfly_visible():
    import math

    from tombo.export.video import FOVY, SIDE_MIN_WIDTH, _Cameras, body_span

    for drift, tracks in ((0.05, False), (40.0, True)):
        traj = _traj(9.0, drift)
        cams = _Cameras(traj, "side", 640, 480)
        width = 2 * cams.distance * math.tan(math.radians(FOVY) / 2) * 640 / 480
        assert body_span(traj) / width >= SIDE_MIN_WIDTH - 1e-9
        assert cams.track == tracks


def test_the_page_shows_the_seed_given():
    from tombo.export.web import given_seed

    assert given_seed({"seed": 2**63 + 5, "eval_seed": 0}) == 0
    assert given_seed({"seed": 2**63 + 5, "simulate_seed": 3}) == 3
    assert given_seed({"seed": 7}) == 7


def test_help_shows_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["eval", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "longest flight [s] (default 120.0)" in text and "(default 0)" in text


def test_commands_registered_by_other_packages(tmp_path, monkeypatch, capsys):
    (tmp_path / "tombo_hello.py").write_text(
        "def register(sub):\n"
        "    p = sub.add_parser('hello', help='say hello')\n"
        "    p.add_argument('--name', default='world')\n"
        "    p.set_defaults(func=lambda args: print('hello', args.name) or 0)\n"
        "def broken(sub):\n"
        "    raise RuntimeError('oops')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    points = [metadata.EntryPoint("hello", "tombo_hello:register", "tombo.commands"),
              metadata.EntryPoint("oops", "tombo_hello:broken", "tombo.commands"),
              metadata.EntryPoint("train", "tombo_hello:register", "tombo.commands")]
    monkeypatch.setattr(metadata, "entry_points",
                        lambda group=None: [p for p in points if p.group == group])
    assert main(["hello", "--name", "tombo"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "hello tombo\n"
    assert "`oops`" in captured.err and "`train`, a built-in command; ignored" in captured.err
    sys.modules.pop("tombo_hello", None)


def test_reproduce_is_there_built_in_or_registered_by_the_experiments():
    from tombo.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert "reproduce" in sub.choices
