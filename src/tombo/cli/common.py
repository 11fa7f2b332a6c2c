"""What every command group shares: the error rule, the parser, argument types, wind and model
options, the checks made before any work starts (output paths, memory).

The rule: every user error (an argument, a file, a path, a size, a state) is one or two lines on
stderr naming the problem and the fix, exit status 2, with nothing written or lost; only a bug in
tombo gives a traceback. Commands raise :class:`UsageError` (or a library error listed in
``USER_ERRORS``); ``tombo.cli.main`` prints it.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import numpy as np

DEFAULT_COMMANDS = "30,1.0,1.4"


class UsageError(Exception):
    """Bad input from the user: printed as one or two lines, exit status 2."""


class ArgumentError(UsageError):
    """An argument argparse refused; ``usage`` is the command's one-line usage."""

    def __init__(self, message: str, prog: str):
        super().__init__(message)
        self.prog = prog


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Help with every option's default shown (where it has one and the text does not say)."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if ("default" in text or default is None or default is False
                or default == argparse.SUPPRESS or not action.option_strings
                or action.nargs == 0):
            return text
        return f"{text} (default %(default)s)".lstrip()


class Parser(argparse.ArgumentParser):
    """argparse, but an argument error is raised (tombo.cli.main prints it in two lines: the
    error, then a one-line pointer to the help) instead of the whole usage block."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise ArgumentError(message, self.prog)


# ----------------------------------------------------------------------------- argument types


def _number(kind, text: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
    if kind is int:
        if not value.is_integer():
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}")
        return int(value)
    return value


def _at_least(kind, low, *, strict: bool = False, note: str = ""):
    """An argparse type: a finite ``kind`` >= ``low`` (> with ``strict``)."""
    def parse(text: str):
        value = _number(kind, text, "the value")
        if value < low or (strict and value == low):
            word = "an integer " if kind is int else ""
            raise argparse.ArgumentTypeError(f"must be {word}{'>' if strict else '>='} {low}"
                                             f"{note}, got {text}")
        return value
    return parse


positive = _at_least(float, 0, strict=True)  # a finite number > 0
non_negative = _at_least(float, 0)
count = _at_least(int, 1)  # a count: an integer >= 1
threads = _at_least(int, 0, note=" (0: all cores)")  # as the config's threads


def thread_count(value: int | None) -> int | None:
    """The evaluator's ``threads`` for an option value: None (all cores) for None or 0."""
    return value or None


def vector(text: str, name: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(np.isfinite(values)):
        raise UsageError(f"{name} must be three numbers VX,VY,VZ in m/s (e.g. 2,0,0), got {text!r}")
    return values


# ----------------------------------------------------------------------------- shared options


def add_wind_arguments(p: argparse.ArgumentParser, *, overrides: bool = False) -> None:
    """The wind options of every command that simulates. ``overrides``: they leave the
    config's wind alone unless given (train, eval)."""
    from tombo.config import choices, keys

    g = p.add_argument_group("wind (default: the config's)" if overrides else "wind")
    g.add_argument("--wind", default=None if overrides else "0,0,0", metavar="VX,VY,VZ",
                   help="steady wind [m/s]")
    g.add_argument("--turbulence", default=None if overrides else "none",
                   choices=choices("wind.turbulence"),
                   help="Dryden turbulence (MIL-F-8785C): a level, or wind: from the steady wind")
    g.add_argument("--gust", default=None, metavar="VX,VY,VZ",
                   help="peak of one 1 - cosine gust [m/s]")
    g.add_argument("--gust-at", type=non_negative, default=keys()["wind.gust_at"].default,
                   metavar="SECONDS",
                   help="gust start time [s]")
    g.add_argument("--gust-seconds", type=positive,
                   default=keys()["wind.gust_seconds"].default, metavar="SECONDS",
                   help="gust duration [s]")


def add_inset_argument(p: argparse.ArgumentParser) -> None:
    """``--inset`` / ``--no-inset``: the video's close-up of the dragonfly (default auto)."""
    from tombo.export.video import INSET_BELOW

    p.add_argument("--inset", action=argparse.BooleanOptionalAction, default=None,
                   help="a close-up of the dragonfly (the follow camera) in the lower right "
                        "corner (default: where the fixed view shows it narrower than "
                        f"{INSET_BELOW * 100:.0f}%% of the frame)")


def wind_given(args: argparse.Namespace) -> bool:
    return args.wind is not None or args.turbulence is not None or args.gust is not None


def wind_from_args(args: argparse.Namespace):
    from tombo.wind import Gust, WindConfig

    gusts = ()
    if args.gust is not None:
        gusts = (Gust(vector(args.gust, "--gust"), args.gust_at, args.gust_seconds),)
    try:
        return WindConfig(steady=vector(args.wind or "0,0,0", "--wind"),
                          turbulence=args.turbulence or "none", gusts=gusts)
    except ValueError as e:
        raise UsageError(str(e)) from None


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    from tombo.config import keys

    key = keys()
    g = p.add_argument_group("model and air")
    g.add_argument("--scale", type=float, default=key["model.scale"].default,
                   help="model size: 1 = the seed's 10x dragonfly, 0.1 = real size")
    g.add_argument("--drag", default=key["air.mode"].default, choices=key["air.mode"].choices,
                   help="air sample points: evenly spaced or random every step (seed §2.2)")
    g.add_argument("--points", type=int, default=key["air.points"].default,
                   help="points per face (seed: 100)")
    g.add_argument("--law", default=key["air.law"].default, choices=key["air.law"].choices,
                   help="drag: seed Eq. 1; pressure: flat-plate normal force")


def model_from_args(args: argparse.Namespace):
    """The model the options ask for, its MJCF and its ModelConfig."""
    from tombo.air import AirConfig
    from tombo.model import ModelConfig, build_model_and_xml

    try:
        config = ModelConfig(scale=args.scale, air=AirConfig(points=args.points, mode=args.drag,
                                                             law=args.law))
    except ValueError as e:
        raise UsageError(str(e)) from None
    model, xml = build_model_and_xml(config)
    return model, xml, config


# ----------------------------------------------------------------------------- checks first


def whole_steps(interval: float, timestep: float, option: str) -> None:
    """UsageError unless ``interval`` is a whole number of physics steps."""
    n = round(interval / timestep)
    if n < 1 or abs(n * timestep - interval) > 1e-9 * max(1.0, interval):
        raise UsageError(f"{option} must be a whole number of physics steps ({timestep:g} s), "
                         f"got {interval:g}")


def writable(path: str | os.PathLike | None, option: str, *, directory: bool = False,
             suffixes: tuple[str, ...] = ()) -> Path | None:
    """``path`` checked before the work starts (tombo.io.check_writable), with its suffix."""
    from tombo.io import check_writable

    if path is None:
        return None
    path = check_writable(Path(path), directory=directory, what=option)
    if suffixes and path.suffix.lower() not in suffixes:
        raise UsageError(f"{option} {path}: the name must end in {' or '.join(suffixes)}")
    return path


def available_memory() -> int:
    """Bytes this process may still allocate: MemAvailable (Linux), else physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 62


def _gb(n: float) -> str:
    return f"{n / 1e9:,.1f} GB" if n >= 1e8 else f"{n / 1e6:,.0f} MB"


def flight_bytes(model, population: int, seconds: float, control_dt: float,
                 recorded: int = 0, frame_dt: float | None = None) -> float:
    """What a batch flight of ``population`` for ``seconds`` holds in memory at least: each
    simulation's MjData, the per-control-step records (altitude, uprightness, 2 horizontal
    coordinates: 4 float64) and each recorded trajectory's frames (qpos, body poses)."""
    import mujoco

    data = mujoco.MjData(model)
    per_data = 0
    for name in dir(data):
        try:
            value = getattr(data, name)
        except Exception:  # (properties that need a state)
            continue
        per_data += value.nbytes if isinstance(value, np.ndarray) else 0
    steps = seconds / control_dt
    frames = seconds / (frame_dt or control_dt) + 1
    per_frame = 8 * (model.nq + 7 * (model.nbody - 1))
    return population * (per_data + 32 * steps) + recorded * frames * per_frame


def check_memory(needed: float, what: str, fix: str) -> None:
    """UsageError, before the work starts, where ``needed`` bytes exceed what is available."""
    have = available_memory()
    if needed > have:
        raise UsageError(f"{what} would need about {_gb(needed)} of memory; "
                         f"{_gb(have)} is available\n{fix}")
