"""``tombo simulate``, ``render``, ``export``, ``view``, ``serve`` and ``play``: flights and
their animation (``tombo.export``)."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from tombo.cli.common import (
    DEFAULT_COMMANDS,
    UsageError,
    add_inset_argument,
    add_model_arguments,
    add_wind_arguments,
    check_memory,
    count,
    model_from_args,
    non_negative,
    positive,
    thread_count,
    threads,
    whole_steps,
    wind_from_args,
    writable,
)

CLIP_SECONDS = 3.0  # s of flight that `render` shows unless --all or --seconds: 24 s of video
PREVIEW_SIZE = (320, 240)
SIMULATE_FRAME_DT = 0.002  # s: 500 fps
RENDER_HELP = f"""\
Render a flight headless with MuJoCo's renderer (OSMesa or EGL, chosen automatically; MUJOCO_GL
overrides). Output by suffix: .mp4 or .gif (needs `pip install 'tombo[render]'`) or .png (one
still, at --at). Slow motion: frame k shows simulated time START + k * SPEED / FPS; the default
speed 1/8 at 30 fps steps 1/240 s per frame, so a 20-40 Hz wing beat advances 1/12-1/6 of a beat
per frame instead of aliasing into stillness. A video shows the first {CLIP_SECONDS:g} s of
flight from --start unless --all, --seconds or --end says otherwise (at 1/8 speed every second
of flight is 8 s of video and 240 frames); it says how many frames, and how long they will
take (estimated from a one-frame probe), before it starts. --preview:
{PREVIEW_SIZE[0]}x{PREVIEW_SIZE[1]} in real time, for a quick look (the wing beats alias)."""


# ----------------------------------------------------------------------------- simulate


def _commands(text: str) -> tuple[float, float, float]:
    try:
        f, a, t = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(
            f"--commands must be F,A,TAU (Hz, rad, rad), e.g. 30,1.0,1.4; got {text!r}") from None
    return f, a, t


def cmd_simulate(args: argparse.Namespace) -> int:
    from tombo import sim, wings
    from tombo.cli.common import flight_bytes
    from tombo.controllers import MLP
    from tombo.progress import Progress

    out = writable(args.save_trajectory, "--save-trajectory", suffixes=(".npz",))
    if not 0 <= args.record < args.population:
        raise UsageError(f"--record must be an individual 0..{args.population - 1}")
    model, xml, _ = model_from_args(args)
    wind = wind_from_args(args)
    if out is not None:
        whole_steps(args.frame_dt, model.opt.timestep, "--frame-dt")
    if args.seconds < sim.CONTROL_DT:
        raise UsageError(f"--seconds must be at least one control step ({sim.CONTROL_DT:g} s)")
    check_memory(flight_bytes(model, args.population, args.seconds, sim.CONTROL_DT,
                              recorded=int(out is not None), frame_dt=args.frame_dt),
                 f"{args.population} flights of {args.seconds:g} s",
                 "use a smaller --population or --seconds")
    controller_name = args.controller or ("constant" if args.commands else "random")
    if controller_name == "constant":
        try:
            controller = wings.constant(model, *_commands(args.commands or DEFAULT_COMMANDS))
        except ValueError as e:
            raise UsageError(f"--commands: {e}") from None
    else:  # the seed's network before learning: random weights (seed Fig. 2)
        controller = MLP.random(args.population, np.random.default_rng(args.seed),
                                wings.command_ranges(model))
    evaluator = sim.Evaluator(model, args.population, threads=thread_count(args.threads),
                              model_xml=xml)
    record = [args.record] if out is not None else []
    with Progress(args.seconds, "simulate", unit=" s",
                  enabled=not (args.json or args.quiet)) as bar:
        result = evaluator.run(controller, args.seconds, seed=args.seed, wind=wind,
                               record=record, frame_dt=args.frame_dt, progress=bar.update)
    summary = {
        "population": args.population,
        "seconds": args.seconds,
        "airtime_s": {"min": float(result.airtime.min()),
                      "median": float(np.median(result.airtime)),
                      "max": float(result.airtime.max())},
        "final_altitude_m": {"median": float(np.nanmedian(result.altitude[:, -1]))
                             if (~result.failed).any() else None},
        "touched_ground": int(result.touched.sum()),
        "failed": [str(f) for f in result.failures],
    }
    if args.json:  # (the results first: an error writing the trajectory loses nothing)
        print(json.dumps(summary, indent=2), flush=True)
    else:
        a = summary["airtime_s"]
        print(f"{args.population} dragonflies, {args.seconds:g} s: airtime min {a['min']:.2f} s, "
              f"median {a['median']:.2f} s, max {a['max']:.2f} s; "
              f"{summary['touched_ground']} touched the ground; {len(result.failures)} failed")
        for f in result.failures[:10]:
            print(f"  {f}")
        sys.stdout.flush()
    if out is not None:
        traj = result.trajectories[args.record]
        traj.meta["simulate_seed"] = args.seed  # (the page's header shows the seed given)
        try:
            traj.save(out)
        except OSError as e:
            raise UsageError(f"cannot write {out} ({e.strerror or e}); the results are above\n"
                             "choose another --save-trajectory path") from None
        if not args.json:
            print(f"trajectory of individual {args.record}: {out}")
    return 0


# ----------------------------------------------------------------------------- render


def clip(args: argparse.Namespace, traj) -> tuple[float | None, float | None, str]:
    """The simulated time range a video shows, and what it is, for the announcement."""
    t0, t1 = float(traj.time[0]), float(traj.time[-1])
    start = args.start
    if start is not None and not t0 <= start <= t1:
        raise UsageError(f"--start {start:g} is outside the flight ({t0:g}..{t1:g} s)")
    first = t0 if start is None else start
    whole = f"the whole {t1 - t0:g} s flight"
    if args.all:
        return start, args.end, whole if start is None else f"{t1 - first:g} s from {first:g}"
    if args.seconds is not None or args.end is not None:
        end = min(first + args.seconds, t1) if args.seconds is not None else args.end
        return start, end, f"{min(end, t1) - first:g} s of the {t1 - t0:g} s flight"
    if t1 - first <= CLIP_SECONDS:
        return start, None, whole
    return start, first + CLIP_SECONDS, (f"the first {CLIP_SECONDS:g} s of the {t1 - t0:g} s "
                                         "flight; --all for all of it, or --seconds S")


def cmd_render(args: argparse.Namespace) -> int:
    from tombo.export.gl import choose_gl
    from tombo.trajectory import Trajectory

    out = writable(args.out, "-o", suffixes=(".mp4", ".gif", ".png"))
    width, height = PREVIEW_SIZE if args.preview else args.size
    width, height = args.width or width, args.height or height
    if not (16 <= width <= 8192 and 16 <= height <= 8192):
        raise UsageError(f"frame size {width}x{height} out of range: 16 to 8192 pixels a side")
    speed = 1.0 if args.preview and args.speed is None else args.speed
    from tombo.export.video import DEFAULT_SPEED, frame_times

    speed = DEFAULT_SPEED if speed is None else speed
    traj = Trajectory.load(args.trajectory)
    t0, t1 = float(traj.time[0]), float(traj.time[-1])
    frames = (t1 - t0) * args.fps / speed + 1  # at most: the times of every frame
    check_memory(8 * 4 * frames, f"{frames:.3g} frame times at --fps {args.fps:g} and --speed "
                 f"{speed:g}", "use a lower --fps or a higher --speed")
    still = out.suffix.lower() == ".png"
    if still:
        start, end = args.start, args.end
        if args.at is not None and not t0 - 1e-9 <= args.at <= t1 + 1e-9:
            raise UsageError(f"--at {args.at:g} is outside the flight ({t0:g}..{t1:g} s)\n"
                             "choose a time within it (default: the middle)")
    else:
        start, end, what = clip(args, traj)
        times = frame_times(traj, args.fps, speed, start, end)
        video_s = len(times) / args.fps
        print(f"tombo render: {len(times)} frames of {width}x{height}, a {video_s:.1f} s video "
              f"at {args.fps:g} fps and speed {speed:g} ({what})", file=sys.stderr)
    choose_gl()  # before the renderer's first OpenGL context in this process
    from tombo.export.video import render

    written = render(traj, out, camera=args.camera, fps=args.fps, width=width, height=height,
                     speed=speed, start=start, end=end, at=args.at, path=not args.no_path,
                     progress=not args.quiet, estimate=not still, inset=args.inset)
    print(f"wrote {written}")
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--size must be WIDTHxHEIGHT, e.g. 640x480; got {text!r}"
                                         ) from None
    return w, h


# ----------------------------------------------------------------------------- export, view


def check_keys(traj, fps: float | None) -> None:
    """Refuse, before the work, a key rate whose keys (every body's position and rotation, and
    the interpolation's copies of them) cannot fit in memory."""
    if fps is None:
        return
    keys = (float(traj.time[-1]) - float(traj.time[0])) * fps + 1
    check_memory(keys * len(traj.body_names) * 7 * 8 * 4, f"{keys:.3g} keys at --fps {fps:g}",
                 "use a lower --fps (default: the trajectory's own frames)")


def cmd_export(args: argparse.Namespace) -> int:
    from tombo.trajectory import Trajectory

    out = writable(args.out, "-o", suffixes=(".glb", ".html", ".htm"))
    traj = Trajectory.load(args.trajectory)
    check_keys(traj, args.fps)
    if out.suffix.lower() == ".glb":
        from tombo.export.gltf import export_gltf

        written = export_gltf(traj, out, fps=args.fps)
    else:
        from tombo.export.web import export_html

        written = export_html(traj, out, fps=args.fps)
    print(f"wrote {written}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """The web viewer: write the page, and serve it on 127.0.0.1 with --serve."""
    from tombo.export.web import export_html, serve
    from tombo.trajectory import Trajectory

    out = writable(args.out, "-o", suffixes=(".html", ".htm"))
    traj = Trajectory.load(args.trajectory)
    check_keys(traj, args.fps)
    written = export_html(traj, out, fps=args.fps)
    print(f"wrote {written}")
    if args.serve:
        serve(written, host="127.0.0.1", port=args.port)
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from tombo.export.web import serve

    serve(args.path, host=args.host, port=args.port)
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    from tombo.export.replay import check_display, play
    from tombo.trajectory import Trajectory

    check_display()
    play(Trajectory.load(args.trajectory), speed=args.speed, loop=not args.once)
    return 0


# ----------------------------------------------------------------------------- the parsers


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port 0..65535 (0: any free one), got {text}")
    return value


def register(sub) -> None:
    from tombo.export.video import CAMERAS, DEFAULT_SPEED

    p = sub.add_parser("simulate", help="fly a population and print what happened")
    p.add_argument("--population", type=count, default=50, help="dragonflies")
    p.add_argument("--seconds", type=positive, default=5.0, help="simulated time [s]")
    p.add_argument("--controller", default=None, choices=("random", "constant"),
                   help="random: 9-24-12 networks with random weights (the seed before learning;"
                        " the default); constant: --commands for every wing")
    p.add_argument("--commands", default=None, metavar="F,A,TAU",
                   help="frequency Hz, amplitude rad, twist rad for every wing (implies "
                        f"--controller constant; default {DEFAULT_COMMANDS})")
    p.add_argument("--seed", type=int, default=0, help="random weights, drag points, turbulence")
    p.add_argument("--threads", type=threads, default=None, help="default 0: all cores")
    p.add_argument("--save-trajectory", default=None, metavar="PATH.npz",
                   help="record one individual's flight (for render, export, view)")
    p.add_argument("--record", type=int, default=0, help="individual to record")
    p.add_argument("--frame-dt", type=positive, default=SIMULATE_FRAME_DT,
                   help="trajectory frame interval [s] (default 0.002: 500 fps)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_model_arguments(p)
    add_wind_arguments(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("render", help="a flight as video (.mp4, .gif) or a still (.png), headless",
                       description=RENDER_HELP)
    p.add_argument("trajectory", metavar="FLIGHT.npz",
                   help="from `tombo simulate --save-trajectory` or `tombo eval`")
    p.add_argument("-o", "--out", required=True, metavar="OUT",
                   help="flight.mp4, flight.gif or still.png")
    p.add_argument("--camera", choices=CAMERAS, default="follow",
                   help="follow: close behind the dragonfly (default); fixed: the whole flight "
                        "from a fixed point; side: along +y, following where the whole flight "
                        "would show the dragonfly too small")
    p.add_argument("--fps", type=positive, default=30.0, help="video frames per second")
    p.add_argument("--size", type=_size, default=(640, 480), metavar="WxH",
                   help="frame size (default 640x480)")
    p.add_argument("--width", type=int, default=None, help="frame width (overrides --size)")
    p.add_argument("--height", type=int, default=None, help="frame height (overrides --size)")
    p.add_argument("--speed", type=positive, default=None,
                   help=f"simulated seconds per video second (default {DEFAULT_SPEED:g}: slow "
                        "motion; 1 with --preview)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--all", action="store_true", help="the whole flight")
    g.add_argument("--seconds", type=positive, default=None, metavar="S",
                   help=f"S seconds of flight from --start (default {CLIP_SECONDS:g})")
    p.add_argument("--start", type=non_negative, default=None, metavar="S",
                   help="from time S [s] (default: the flight's start)")
    p.add_argument("--end", type=positive, default=None, metavar="S", help="up to time S [s]")
    p.add_argument("--at", type=non_negative, default=None, metavar="S",
                   help="the still's time [s] (.png; default the middle)")
    p.add_argument("--preview", action="store_true",
                   help=f"{PREVIEW_SIZE[0]}x{PREVIEW_SIZE[1]} in real time (speed 1): a quick "
                   "look")
    p.add_argument("--no-path", action="store_true", help="leave the yellow path out")
    add_inset_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("export", help="a flight as glTF (.glb) or a self-contained web page")
    p.add_argument("trajectory", metavar="FLIGHT.npz")
    p.add_argument("-o", "--out", required=True, metavar="OUT",
                   help="flight.glb (Blender, three.js, ...) or flight.html (three.js viewer)")
    p.add_argument("--fps", type=positive, default=None,
                   help="key rate per simulated second (default: the trajectory's frames)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("view", help="a flight as a self-contained web page (three.js)")
    p.add_argument("trajectory", metavar="FLIGHT.npz")
    p.add_argument("-o", "--out", default="flight.html", metavar="PAGE.html", help="the page")
    p.add_argument("--fps", type=positive, default=None,
                   help="key rate per simulated second (default: the trajectory's frames)")
    p.add_argument("--serve", action="store_true", help="then serve it on 127.0.0.1")
    p.add_argument("--port", type=_port, default=8000, help="with --serve; 0 picks a free one")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("serve", help="serve one viewer page (or a trajectory's) on 127.0.0.1")
    p.add_argument("path", metavar="PAGE.html|FLIGHT.npz")
    p.add_argument("--port", type=_port, default=8000, help="0 picks a free one")
    p.add_argument("--host", default="127.0.0.1",
                   help="default 127.0.0.1 (this machine only); 0.0.0.0 shows the page to the "
                   "network")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("play", help="replay a flight in MuJoCo's viewer (needs a display)")
    p.add_argument("trajectory", metavar="FLIGHT.npz")
    p.add_argument("--speed", type=positive, default=DEFAULT_SPEED,
                   help="simulated seconds per second (default 1/8)")
    p.add_argument("--once", action="store_true", help="stop at the end instead of looping")
    p.set_defaults(func=cmd_play)

