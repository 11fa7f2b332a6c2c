"""tombo: flapping flight learned inside a physics engine, turned into 3D animation.

Subcommands:
  train      evolve a controller as the seed did (GA, seed's fitness), into a run directory
  eval       test a trained controller as the seed did (random drag by default)
  steer      station keeping: steer a hover controller to the point
  fly        fly a controller along a path (t,x,y,z points) and export the flight
  plot       the fitness curve and flight path of a training run
  reproduce  re-run every experiment of the seed and write REPORT.md
  simulate   fly (or fall) a population of dragonflies and print what happened
  render     a flight as video (.mp4, .gif) or a still (.png), headless
  export     a flight as glTF (.glb) for Blender and game engines, or a web page (.html)
  view       a flight as a self-contained web page (--serve: on 127.0.0.1)
  serve      serve a flight's web page on 127.0.0.1
  play       replay a flight in MuJoCo's interactive viewer
  bench      measure simulation speed: open loop, closed loop, air model's cost
  viewer     open the dragonfly in MuJoCo's interactive viewer (plugins loaded)
  info       versions, the plugin library, the model's numbers
  demo       what `make demo` runs

Every user error is one or two lines on stderr and exit status 2.
"""

# The command line is a thin layer over the library, one module per group of commands:
# tombo.cli.training (train, eval, steer, plot), tombo.cli.flights (simulate and the exports),
# tombo.cli.fly (fly: a controller along a path),
# tombo.cli.tools (bench, info, viewer, demo), each with register(subparsers). Other packages
# add commands through the entry-point group "tombo.commands" (ENTRY_POINTS): each entry point
# is a function register(subparsers) that adds its subparser with set_defaults(func=...);
# func(args) returns the exit status and raises tombo.cli.UsageError for bad input.

from __future__ import annotations

import importlib
import os
import signal
import sys
import threading
from importlib import metadata

from tombo.cli.common import (  # noqa: F401  (the names other modules import from tombo.cli)
    DEFAULT_COMMANDS,
    ArgumentError,
    Formatter,
    Parser,
    UsageError,
    add_model_arguments,
    add_wind_arguments,
    model_from_args,
    wind_from_args,
)

GROUPS = ("tombo.cli.training", "tombo.cli.flights", "tombo.cli.fly", "tombo.cli.tools")
ENTRY_POINTS = "tombo.commands"
VECTOR_OPTIONS = ("--wind", "--gust")


def commands() -> dict[str, metadata.EntryPoint]:
    """The commands other installed packages register (entry-point group ``tombo.commands``)."""
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINTS)}


def build_parser() -> Parser:
    parser = Parser(prog="tombo", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in GROUPS:
        importlib.import_module(name).register(sub)
    plugins = commands()
    for name, ep in sorted(plugins.items()):
        if name in sub.choices:
            print(f"tombo: note: {ep.value} registers `{name}`, a built-in command; ignored",
                  file=sys.stderr)
            continue
        try:
            ep.load()(sub)
        except Exception as e:  # a broken plugin must not take the other commands down
            print(f"tombo: note: the command `{name}` ({ep.value}) could not be loaded: "
                  f"{type(e).__name__}: {e}", file=sys.stderr)
    return parser


def _join_negative_vectors(argv: list[str]) -> list[str]:
    """``--wind -2,0,0`` as ``--wind=-2,0,0`` (argparse takes "-2,0,0" for an option)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in VECTOR_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-") \
                and argv[i + 1][1:2].isdigit():
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


def user_errors() -> tuple[type[BaseException], ...]:
    """The library's exceptions for bad input: each message names the problem and the fix."""
    from tombo.config import ConfigError
    from tombo.export import ExportError
    from tombo.export.gl import GLUnavailable
    from tombo.io import OutputError
    from tombo.paths import PathError
    from tombo.runs import RunError
    from tombo.trajectory import TrajectoryError

    return (UsageError, ConfigError, RunError, TrajectoryError, OutputError, ExportError,
            GLUnavailable, PathError)


def error(message: str) -> int:
    """Print a user error (at most two lines) and return exit status 2."""
    lines = [line for line in str(message).splitlines() if line.strip()] or ["(no message)"]
    print(f"tombo: error: {lines[0]}", file=sys.stderr)
    if len(lines) > 1:
        print("  " + " ".join(line.strip() for line in lines[1:]), file=sys.stderr)
    return 2


def _terminated(signum, frame):
    """SIGTERM (kill, timeout) as an exit that unwinds: the half-written outputs' cleanup
    (``finally``) runs, as after Ctrl-C, instead of leaving them behind."""
    print("tombo: terminated", file=sys.stderr)
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    argv = _join_negative_vectors(list(sys.argv[1:] if argv is None else argv))
    try:
        args = build_parser().parse_args(argv)
    except ArgumentError as e:
        prog = e.prog
        if prog == "tombo" and argv and not argv[0].startswith("-") and \
                str(e).startswith("unrecognized arguments"):
            prog = f"tombo {argv[0]}"  # the top parser reports a command's unknown options
        return error(f"{e}\nusage: {prog} ... (see {prog} --help)")
    if threading.current_thread() is not threading.main_thread():
        return _run(args)
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        return _run(args)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _run(args) -> int:
    try:
        return args.func(args)
    except ImportError as e:  # an optional extra that is not installed: the message says which
        return error(str(e))
    except KeyboardInterrupt:
        print("tombo: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader left (`tombo eval --json | head`): stop quietly
        # what Python's docs advise: point stdout at devnull so that its flush at exit is silent
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports a process a closed pipe stopped
    except Exception as e:
        if isinstance(e, user_errors()):
            return error(str(e))
        if isinstance(e, OSError) and e.filename is not None:  # the machine's, not tombo's
            return error(f"{e.filename}: {e.strerror or e}\ncheck the path and its permissions "
                         "or free space")
        raise
