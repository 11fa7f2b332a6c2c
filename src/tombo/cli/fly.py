"""``tombo fly``: fly a controller along a path and export the flight (``tombo.pilot``)."""

from __future__ import annotations

import argparse
import json
import sys

from tombo.cli.common import (
    UsageError,
    add_inset_argument,
    add_wind_arguments,
    check_memory,
    positive,
    thread_count,
    threads,
    whole_steps,
    wind_from_args,
    wind_given,
    writable,
)

OUTPUTS = (".npz", ".glb", ".html", ".htm", ".mp4")
FRAME_DT = 0.004  # s: 250 fps, as tombo eval
FLY_HELP = """\
Fly PILOT (a run directory or controller file) along PATH: a CSV with the header t,x,y,z
(seconds, metres; z up) or JSON {"points": [[t, x, y, z], ...]}. The flight starts at the
path's first point, level, at rest, heading along the path, and lasts the path's duration
(--duration: longer or shorter). OUT by its suffix: .npz (the trajectory, for render, export,
view), .glb (Blender: the flight and the path, a cyan line, beside it), .html (the web page,
the same) or .mp4 (the whole flight, the path in cyan). A pilot trained with --preset pilot
flies as it is; a station-keeping controller keeps station at the path's moving point; a hover
controller that sees its velocity is steered along the path (as tombo steer); one that sees
only the seed's nine inputs is refused. A path faster than the pilot was trained for is refused
(--max-speed flies it anyway)."""


def _report_text(r: dict) -> str:
    return "\n".join([
        f"{r['controller']} ({r['flown_as']}) along {r['path']}, {r['duration_s']:g} s in "
        f"{r['drag']} drag:",
        f"  airtime          {r['airtime_s']:8.2f} s",
        f"  path RMS / max   {r['path_rmse_m']:8.3f} / {r['path_max_m']:.3f} m (from the "
        "path's point at the same time)",
        f"  altitude RMSE    {r['altitude_rmse_m']:8.3f} m (from the path's altitude)",
        f"  upside down      {r['upside_down_fraction']:8.3f} of the airtime",
        f"  commands at a limit {r['command_limit_fraction']:5.3f}",
        f"  failed           {r['failed']:8d}"])


def cmd_fly(args: argparse.Namespace) -> int:
    from tombo import config as cfg
    from tombo import paths, pilot
    from tombo.cli.common import flight_bytes
    from tombo.model import build_model

    out = writable(args.out, "-o", suffixes=OUTPUTS)
    video = out.suffix.lower() == ".mp4"
    ready = pilot.prepare(args.pilot)
    limit, why = pilot.speed_limit(ready)
    if args.max_speed is not None:
        limit, why = args.max_speed, " (--max-speed)"
    path = paths.load(args.path, max_speed=limit, why=why)
    seconds = path.duration if args.duration is None else args.duration
    model = build_model(cfg.model_config(ready.config))
    control_dt = ready.config["episode"]["control_dt"]
    if seconds < control_dt:
        raise UsageError(f"the flight must last at least one control step ({control_dt:g} s); "
                         f"the path lasts {path.duration:g} s\ngive a longer path or --duration")
    whole_steps(args.frame_dt, model.opt.timestep, "--frame-dt")
    check_memory(flight_bytes(model, 1, seconds, control_dt, recorded=1, frame_dt=args.frame_dt),
                 f"a flight of {seconds:g} s recorded every {args.frame_dt:g} s",
                 "use a shorter --duration or a larger --frame-dt")
    if video:
        from tombo.export.gl import choose_gl
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise UsageError("writing .mp4 needs imageio-ffmpeg\ninstall it with pip install "
                             "'tombo[render]', or write .npz/.glb/.html") from None
        choose_gl()
    if out.suffix.lower() in (".html", ".htm"):
        from tombo.export.web import three_dir

        three_dir()  # (three.js, which the page embeds, is there: before the flight)
    wind = wind_from_args(args) if wind_given(args) else None
    quiet = args.json or args.quiet
    if not quiet:
        print(f"tombo fly: {ready.controller['path']} ({ready.how}) along {path.name} "
              f"({len(path.t)} points, {path.duration:g} s), {seconds:g} s in {args.drag} drag "
              f"-> {out}", file=sys.stderr, flush=True)
    from tombo.progress import Progress

    with Progress(seconds, "fly", unit=" s", enabled=not quiet) as bar:
        report, traj = pilot.fly(ready, path, duration=seconds, drag=args.drag, seed=args.seed,
                                 wind=wind, threads=thread_count(args.threads),
                                 frame_dt=args.frame_dt, progress=bar.update)
    print(json.dumps(report, indent=2) if args.json else _report_text(report), flush=True)
    written = _write(traj, out, args)
    if not args.json:
        print(f"wrote {written}")
    return 0


def _write(traj, out, args):
    """The flight as ``out``, by its suffix."""
    suffix = out.suffix.lower()
    if suffix == ".npz":
        traj.save(out)
        return out
    if suffix == ".glb":
        from tombo.export.gltf import export_gltf

        return export_gltf(traj, out)
    if suffix in (".html", ".htm"):
        from tombo.export.web import export_html

        return export_html(traj, out)
    from tombo.export.video import render

    return render(traj, out, camera=args.camera, speed=args.speed, progress=not args.quiet
                  and not args.json, estimate=not args.json and not args.quiet, inset=args.inset)


def register(sub) -> None:
    from tombo.config import choices
    from tombo.export.video import CAMERAS

    p = sub.add_parser("fly", help="fly a controller along a path (CSV or JSON t,x,y,z) and "
                       "export the flight", description=FLY_HELP)
    p.add_argument("pilot", metavar="PILOT", help="a run directory or controller file")
    p.add_argument("--path", required=True, metavar="PATH.csv|PATH.json",
                   help="the path: t,x,y,z points (seconds, metres)")
    p.add_argument("-o", "--out", required=True, metavar="OUT",
                   help="flight.npz, flight.glb, flight.html or flight.mp4")
    p.add_argument("--duration", type=positive, default=None, metavar="SECONDS",
                   help="flight length [s] (default: the path's)")
    p.add_argument("--drag", default="random", choices=choices("air.mode"),
                   help="air sample points (as tombo eval)")
    p.add_argument("--seed", type=int, default=0, help="random drag points and turbulence")
    p.add_argument("--max-speed", type=positive, default=None, metavar="M_PER_S",
                   help="the fastest path segment flown (default: the pilot's training speed)")
    p.add_argument("--threads", type=threads, default=None, help="default 0: all cores")
    p.add_argument("--frame-dt", type=positive, default=FRAME_DT,
                   help="trajectory frame interval [s] (default 0.004: 250 fps)")
    p.add_argument("--camera", choices=CAMERAS, default="fixed",
                   help="the video's camera (.mp4; as tombo render)")
    p.add_argument("--speed", type=positive, default=1.0,
                   help="the video's simulated seconds per second (.mp4; 1: real time, the "
                        "wing beats alias)")
    add_inset_argument(p)
    p.add_argument("--json", action="store_true",
                   help="print the report as JSON (and nothing on stderr)")
    p.add_argument("--quiet", action="store_true", help="no announcement or progress bar")
    add_wind_arguments(p, overrides=True)
    p.set_defaults(func=cmd_fly)
