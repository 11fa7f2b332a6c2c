"""Helpers the test modules share: the command line run in this process (``cli``), one tiny
trained run for the whole session (``tiny_run``), and the skip for tests that draw with OpenGL
(``needs_gl``)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import pytest


@dataclass
class Ran:
    """A command's exit status and what it printed (named as ``subprocess.CompletedProcess``)."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capsys):
    """``cli(*argv, check=True)``: ``tombo.cli.main`` in this process, as ``python -m tombo.cli``
    would run it (an argparse exit, e.g. ``--help``, gives its status), with stdout and stderr
    captured. ``check``: a nonzero status fails the test. (A few tests of the process itself,
    its entry point and exit codes, run the real command line in a subprocess.)"""
    from tombo.cli import main

    def run(*argv, check: bool = True) -> Ran:
        capsys.readouterr()  # what came before is not this command's
        try:
            code = main([str(a) for a in argv])
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        out, err = capsys.readouterr()
        if check and code != 0:
            raise AssertionError(f"tombo {' '.join(map(str, argv))} exited {code}:\n{err}")
        return Ran(code, out, err)

    return run


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """A finished run of 2 generations (population 4, 0.2 s episodes), trained once for the
    session: tests read it and copy it before they change it."""
    from tombo import config as cfg
    from tombo.train import train

    run = tmp_path_factory.mktemp("tiny") / "run"
    train(cfg.load(overrides={"generations": 2, "population": 4, "episode.seconds": 0.2}), run)
    return run


def has_gl() -> bool:
    """Whether MuJoCo can draw here: the user's ``MUJOCO_GL``, a display, or an EGL or OSMesa
    library (what ``tombo.export.gl.choose_gl`` chooses from)."""
    from tombo.export import gl

    return bool(os.environ.get("MUJOCO_GL") or gl.has_display() or gl.candidates())


def needs_gl() -> None:
    """Skip the calling test where MuJoCo cannot draw."""
    if not has_gl():
        pytest.skip("no OpenGL for headless rendering (apt-get install libosmesa6)")
