"""Every bad input a clean answer: exit 2, at most two lines on stderr, no traceback, nothing
written (issue 19's rule), through ``tombo.cli.main`` in this process and, for two, the real
command line in a subprocess."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tombo import runs
from tombo.cli import main

UNWRITABLE = "/sys/tombo-test"  # sysfs: not writable, even for root


@pytest.fixture(scope="module")
def files(tmp_path_factory, tiny_run):
    """A tiny finished run (2 generations), a flight of it, a truncated copy, a run with a
    corrupt last checkpoint."""
    root = tmp_path_factory.mktemp("inputs")
    run = root / "run"
    shutil.copytree(tiny_run, run)
    assert main(["eval", str(run), "--duration", "0.3", "--save-trajectory",
                 str(root / "flight.npz")]) == 0
    data = (root / "flight.npz").read_bytes()
    (root / "bad.npz").write_bytes(data[: len(data) // 2])
    corrupt = root / "corrupt"
    shutil.copytree(run, corrupt)
    last = runs.checkpoint_path(corrupt, 2)
    last.write_bytes(last.read_bytes()[:1000])
    return root


def _tree(*folders: Path) -> dict:
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns)
            for f in folders for p in sorted(f.rglob("*"))}


RUN, FLIGHT, BAD = "{in}/run", "{in}/flight.npz", "{in}/bad.npz"
CASES = {  # name: (argv, a phrase the message must hold)
    # numbers
    "threads -1": (["simulate", "--threads", "-1"], "0: all cores"),
    "threads x": (["eval", RUN, "--threads", "x"], "--threads"),
    "frame-dt 0": (["simulate", "--frame-dt", "0"], "must be > 0"),
    "frame-dt off the steps": (["simulate", "--frame-dt", "0.0003", "--save-trajectory",
                                "x.npz"], "whole number of physics steps"),
    "eval frame-dt off the steps": (["eval", RUN, "--frame-dt", "0.0003", "--save-trajectory",
                                     "x.npz"], "whole number of physics steps"),
    "eval duration below a control step": (["eval", RUN, "--duration", "0.001"],
                                           "control step"),
    "population 2.5": (["simulate", "--population", "2.5"], "integer"),
    "gust-seconds 0": (["simulate", "--gust-seconds", "0"], "must be > 0"),
    "seconds nan": (["simulate", "--seconds", "nan"], "finite"),
    "seconds below a control step": (["simulate", "--seconds", "0.001"], "control step"),
    "population 0": (["simulate", "--population", "0"], ">= 1"),
    "episodes 0": (["eval", RUN, "--episodes", "0"], ">= 1"),
    "repeats 0": (["bench", "--repeats", "0"], ">= 1"),
    "port 70000": (["serve", FLIGHT, "--port", "70000"], "port"),
    # sizes that cannot fit in memory
    "simulate 1e9 s": (["simulate", "--seconds", "1e9"], "of memory"),
    "eval 1e9 s": (["eval", RUN, "--duration", "1e9"], "of memory"),
    "bench 1e8 population": (["bench", "--population", "1e8"], "of memory"),
    "render --fps 1e12": (["render", FLIGHT, "-o", "x.png", "--fps", "1e12"], "of memory"),
    "export --fps 1e12": (["export", FLIGHT, "-o", "x.glb", "--fps", "1e12"], "of memory"),
    "view --fps 1e12": (["view", FLIGHT, "-o", "x.html", "--fps", "1e12"], "of memory"),
    "train 1e8 population": (["train", "--population", "100000000", "--out", "new"],
                             "of memory"),
    "train population 2 (the GA keeps 2 elites)": (
        ["train", "--population", "2", "--out", "new"], "fewer than the population"),
    # values and keys
    "turbulence gale": (["simulate", "--turbulence", "gale"], "invalid choice"),
    "wind 1,2": (["simulate", "--wind", "1,2"], "three numbers"),
    "unknown config key": (["train", "--set", "nosuch.key=1", "--out", "new"], "nosuch"),
    "render size big": (["render", FLIGHT, "-o", "x.png", "--size", "big"], "WIDTHxHEIGHT"),
    "render .avi": (["render", FLIGHT, "-o", "x.avi"], ".mp4 or .gif or .png"),
    "export .obj": (["export", FLIGHT, "-o", "x.obj"], ".glb or .html"),
    "render --at 999": (["render", FLIGHT, "-o", "x.png", "--at", "999"], "outside the flight"),
    "render --start 999": (["render", FLIGHT, "-o", "x.mp4", "--start", "999"],
                           "outside the flight"),
    "no command": ([], "COMMAND"),
    "unknown command": (["soar"], "invalid choice"),
    "reproduce --only nosuch": (["reproduce", "--out", "new", "--only", "nosuch"],
                                "unknown experiment"),
    "reproduce --seeds 0": (["reproduce", "--out", "new", "--seeds", "0"], ">= 1"),
    # paths that cannot be written
    "train --out": (["train", "--out", UNWRITABLE], "not writable"),
    "eval --save-trajectory": (["eval", RUN, "--save-trajectory", f"{UNWRITABLE}.npz"],
                               "not writable"),
    "simulate --save-trajectory": (["simulate", "--save-trajectory", f"{UNWRITABLE}.npz"],
                                   "not writable"),
    "render -o": (["render", FLIGHT, "-o", f"{UNWRITABLE}.mp4"], "not writable"),
    "export -o": (["export", FLIGHT, "-o", f"{UNWRITABLE}.glb"], "not writable"),
    "view -o": (["view", FLIGHT, "-o", f"{UNWRITABLE}.html"], "not writable"),
    "steer -o": (["steer", RUN, "-o", f"{UNWRITABLE}.npz"], "not writable"),
    "reproduce --out": (["reproduce", "--out", UNWRITABLE], "not writable"),
    "plot --out": (["plot", RUN, "--out", UNWRITABLE], "not writable"),
    "a device (full)": (["export", FLIGHT, "-o", "/dev/full"], "not a regular file"),
    "a folder for a file": (["export", FLIGHT, "-o", "{in}"], "folder"),
    "under a file": (["export", FLIGHT, "-o", "{in}/flight.npz/x.glb"], "not a folder"),
    # files missing, corrupt or of another kind
    "truncated render": (["render", BAD, "-o", "x.png"], "truncated"),
    "truncated export": (["export", BAD, "-o", "x.glb"], "truncated"),
    "truncated view": (["view", BAD, "-o", "x.html"], "truncated"),
    "truncated eval": (["eval", BAD], "corrupt or truncated"),
    "eval a trajectory": (["eval", FLIGHT], "trajectory, not a controller"),
    "init a trajectory": (["train", "--init", FLIGHT, "--out", "new"],
                          "trajectory, not a controller"),
    "render a controller": (["render", f"{RUN}/best.npz", "-o", "x.png"],
                            "a controller, not a flight"),
    "eval a checkpoint": (["eval", f"{RUN}/checkpoints/gen_000001.npz"], "checkpoint"),
    "eval a missing run": (["eval", "{in}/nosuch"], "no such"),
    "eval a folder that is no run": (["eval", "{in}"], "not a run directory"),
    "plot a missing run": (["plot", "{in}/nosuch"], "no metrics"),
    "resume no run": (["train", "--resume", "{in}"], "not a run directory"),
    "missing trajectory": (["render", "{in}/nosuch.npz", "-o", "x.png"], "no such file"),
    "serve a folder": (["serve", "{in}"], "give the page's .html"),
    "serve a missing page": (["serve", "{in}/nosuch.html"], "no such"),
    # states
    "resume with other options": (["train", "--resume", RUN, "--population", "3"],
                                  "leave out other options"),
    "extend to fewer": (["train", "--resume", RUN, "--generations", "1"], "at least"),
    "out holds a run": (["train", "--out", RUN], "already holds a run"),
    "from-last-good alone": (["train", "--from-last-good"], "goes with --resume"),
    "corrupt last checkpoint": (["train", "--resume", "{in}/corrupt"], "--from-last-good"),
    "viewer without display": (["viewer"], "no display"),
    "play without display": (["play", FLIGHT], "no display"),
}


@pytest.mark.parametrize("name", CASES)
def test_bad_input_is_two_lines_exit_2_and_writes_nothing(name, files, tmp_path, monkeypatch,
                                                          capsys):
    argv, phrase = CASES[name]
    argv = [a.replace("{in}", str(files)) for a in argv]
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    before = _tree(files, tmp_path)
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "", out
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 2, err
    assert lines[0].startswith("tombo: error: ") and phrase in err, err
    assert "Traceback" not in err
    assert _tree(files, tmp_path) == before  # nothing written, nothing lost
    assert not Path(UNWRITABLE).exists()


@pytest.mark.parametrize("argv", [  # (all in CASES above too: here the process's exit status)
    ["simulate", "--threads", "-1"],  # argparse's check
    ["train", "--out", UNWRITABLE],  # the library's, after its imports
])
def test_the_real_command_line(argv, files, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "tombo.cli",
                           *(a.replace("{in}", str(files)) for a in argv)],
                          capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert 1 <= len(proc.stderr.strip().splitlines()) <= 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not list(tmp_path.iterdir())


def test_eval_prints_its_results_before_an_error_writing_the_flight(files, tmp_path,
                                                                    monkeypatch, capsys):
    """The flight is flown: where its trajectory cannot be written after all (the disk filled
    up), the report comes first, then the error."""
    from tombo.trajectory import Trajectory

    def full(self, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(Trajectory, "save", full)
    out = tmp_path / "flight.npz"
    assert main(["eval", str(files / "run"), "--duration", "0.2", "--json",
                 "--save-trajectory", str(out)]) == 2
    captured = capsys.readouterr()
    assert '"airtime_s"' in captured.out
    assert "No space left" in captured.err and len(captured.err.strip().splitlines()) == 2
    assert not out.exists()


def test_a_read_only_folder(files, tmp_path, capsys):
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        if os.access(folder, os.W_OK):
            pytest.skip("permission bits do not bind here (root): /sys stands in above")
        assert main(["export", str(files / "flight.npz"), "-o", str(folder / "f.glb")]) == 2
        err = capsys.readouterr().err
        assert "not writable" in err and len(err.strip().splitlines()) == 2
        assert not list(folder.iterdir())
    finally:
        folder.chmod(0o755)


def test_a_reader_that_leaves_stops_it_quietly():
    # `tombo simulate --json | head -c 10`: the pipe's reader is gone before tombo writes
    proc = subprocess.Popen([sys.executable, "-m", "tombo.cli", "simulate", "--json",
                             "--population", "1", "--seconds", "0.02"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipe" not in err, err


@pytest.mark.parametrize("argv, prog", [
    (["eval", "run", "--nope"], "tombo eval"),  # a command's unknown option: its own help
    (["--nope", "train"], "tombo"),  # before any command: the top help
])
def test_an_unknown_option_points_at_the_right_help(argv, prog, cli):
    ran = cli(*argv, check=False)
    assert ran.returncode == 2 and ran.stdout == ""
    assert ran.stderr.splitlines()[-1].strip() == f"usage: {prog} ... (see {prog} --help)"
