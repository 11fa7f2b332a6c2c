"""Long work announced before it starts (issue 19): ``eval`` says what it will fly, with an
estimate from a probe flight, and shows a progress bar on stderr (none with --quiet or --json,
whose stdout stays the JSON alone); the probe changes nothing in the flight it announces.
A render terminated after its announcement leaves nothing behind."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from conftest import needs_gl
from tombo import config as cfg
from tombo import testflight
from tombo.cli import main, training
from tombo.train import train


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("announce") / "run"
    train(cfg.load(overrides={"generations": 1, "population": 4, "episode.seconds": 0.2}), out)
    return str(out)


def test_eval_announces_its_flight_and_shows_progress(run, capsys, monkeypatch):
    monkeypatch.setattr(training, "EVAL_PROBE_SECONDS", 0.05)  # (probed: above 4 of them)
    assert main(["eval", run, "--duration", "0.4", "--episodes", "2"]) == 0
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert lines[0].startswith("tombo eval: 2 flight(s) of up to 0.4 s in random drag (0.8 s "
                               "of simulated flight at most); about ")
    assert "at most (estimated from a 0.05 s probe flight, which took" in lines[0]
    bars = [line for line in lines[1:] if line.startswith("eval [")]
    assert bars and bars[-1].split("]")[1].split()[0] == "100.0%"  # the bar, to its end
    assert len(bars) == len(lines) - 1  # and nothing else
    assert out.startswith(f"{run}/best.npz (generation 1")

    assert main(["eval", run, "--duration", "0.4", "--episodes", "2", "--json"]) == 0
    out_json, err = capsys.readouterr()
    assert err == ""  # --json: stdout the report alone, nothing on stderr
    report = json.loads(out_json)
    assert testflight.format_report(report) == out.rstrip("\n")  # the probe changed nothing
    assert main(["eval", run, "--duration", "0.4", "--episodes", "2", "--quiet"]) == 0
    out_quiet, err = capsys.readouterr()
    assert err == "" and out_quiet == out


def test_a_short_eval_is_announced_without_a_probe(run, capsys, monkeypatch):
    flights = []
    fly = testflight.evaluate_controller
    monkeypatch.setattr(testflight, "evaluate_controller",
                        lambda *a, **kw: flights.append(kw["duration"]) or fly(*a, **kw))
    assert main(["eval", run, "--duration", "0.1"]) == 0  # (at most 4 probes long: no probe)
    assert capsys.readouterr().err.splitlines()[0] == (
        "tombo eval: 1 flight(s) of up to 0.1 s in random drag (0.1 s of simulated flight at "
        "most)")
    assert flights == [0.1]
    monkeypatch.setattr(training, "EVAL_PROBE_SECONDS", 0.02)
    assert main(["eval", run, "--duration", "0.1"]) == 0  # a longer one: the probe first
    assert flights == [0.1, 0.02, 0.1]


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_plot_announces_its_test_flight(run, tmp_path, capsys, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.setattr(training, "EVAL_PROBE_SECONDS", 0.05)
    assert main(["plot", run, "--out", str(tmp_path), "--duration", "0.4"]) == 0
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith(f"tombo plot: testing {run}/best.npz (generation 1) in random "
                               "drag for up to 0.4 s for the flight path; about ")
    assert "(estimated from a 0.05 s probe flight" in lines[0]
    assert lines[-1].startswith("plot: test flight [########################] 100.0%")


@pytest.mark.slow  # (a subprocess that starts OpenGL)
def test_a_terminated_render_leaves_no_partial_video(tmp_path):
    """SIGTERM (kill, timeout) after the announcement: the command unwinds as after Ctrl-C,
    exit 143, and the half-written video is removed."""
    pytest.importorskip("imageio_ffmpeg")
    needs_gl()
    flight = tmp_path / "f.npz"
    assert main(["simulate", "--population", "1", "--seconds", "0.5", "--quiet",
                 "--save-trajectory", str(flight)]) == 0
    proc = subprocess.Popen([sys.executable, "-m", "tombo.cli", "render", str(flight), "-o",
                             str(tmp_path / "f.mp4"), "--all", "--quiet"],  # (121 frames)
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        lines = [proc.stderr.readline() for _ in range(2)]
        assert "one-frame probe" in lines[1], lines
        proc.send_signal(signal.SIGTERM)
        rest = proc.stderr.read()
        assert proc.wait(timeout=60) == 128 + signal.SIGTERM, rest
    finally:
        proc.kill()
        proc.wait()
    assert rest.strip().splitlines()[-1] == "tombo: terminated"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.npz"]
