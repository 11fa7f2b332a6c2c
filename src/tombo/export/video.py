"""Headless video of a flight: MuJoCo's renderer, a camera that follows (or a close-up inset in
a view of the whole flight), the path in yellow.

``render(traj, "flight.mp4")`` rebuilds the simulated model from ``traj.model_xml`` (``import
tombo`` loads the engine plugins it declares), sets each output frame's qpos (interpolated
between the trajectory's frames), runs ``mj_kinematics`` and renders; where the trajectory carries
no MJCF it draws the trajectory's own geoms on mocap bodies instead. Output by the suffix:
``.mp4`` (H.264) and ``.gif`` through imageio-ffmpeg (``pip install 'tombo[render]'``), ``.png``
(one still, no extra needed).

Slow motion. A 20-40 Hz wing beat filmed at 30 fps in real time moves by about one full beat per
frame and aliases into stillness (or a slow false beat). Output frame k shows simulated time
``start + k * speed / fps``; the default ``speed = 1/8`` advances the simulation by 1/240 s per
frame, so a 20 / 30 / 40 Hz beat advances by 1/12, 1/8 and 1/6 of a beat per frame: 6 to 12
frames draw every beat, and only a 240 Hz beat would alias. ``render`` estimates the beat
frequency from the wings' motion and warns where the chosen ``speed`` and ``fps`` put the
phase step within 0.15 beat of a whole number of beats (at speed 1, 30 fps: 20-40 Hz is
0.7-1.3 beats per frame).
"""

from __future__ import annotations

import math
import os
import struct
import sys
import time
import zlib
from pathlib import Path

import numpy as np

from tombo.export import ExportError
from tombo.export.gl import choose_gl
from tombo.export.poses import (
    beat_frequency,
    continuous,
    lerp,
    planned_path,
    root_path,
    smooth,
)
from tombo.io import write_bytes
from tombo.progress import Progress, duration_text

CAMERAS = ("follow", "fixed", "side")
DEFAULT_SPEED = 1.0 / 8.0
FOLLOW_DISTANCE = 0.42        # m: the dragonfly (17 cm) spans about a third of the frame width
FOLLOW_SPANS = 1.5            # a smaller flyer: the camera 1.5 body spans away (anax: 0.18 m)
FOLLOW_SMOOTHING = 0.15       # s: the follow camera's moving average (hides the beat's bob)
AZIMUTH, ELEVATION = 135.0, -18.0
FOVY = 45.0
SIDE_MIN_WIDTH = 0.2          # the side camera shows the dragonfly at least 1/5 frame wide
INSET_SIZE = 1.0 / 3.0        # the close-up inset: a third of the frame's width and height
INSET_BELOW = 0.04            # a fixed view that shows the dragonfly narrower than this
                              # fraction of the frame gets the inset (auto; the side view
                              # follows where it would show it smaller than SIDE_MIN_WIDTH)
INSET_MARGIN, INSET_BORDER = 8, 2  # px: from the frame's corner; its light frame
PATH_RGBA = (1.0, 0.85, 0.05, 1.0)
PLANNED_COLORS = ((0.1, 0.75, 1.0, 1.0), (0.1, 0.45, 0.6, 1.0))  # tombo fly's path: passed, ahead
PATH_AHEAD_RGBA = (0.75, 0.65, 0.15, 1.0)
MAX_PATH_POINTS = 600


def frame_times(traj, fps: float = 30.0, speed: float = DEFAULT_SPEED,
                start: float | None = None, end: float | None = None) -> np.ndarray:
    """Simulated times of the output frames: ``start + k * speed / fps`` up to ``end``."""
    if not fps > 0 or not speed > 0:
        raise ExportError(f"fps and speed must be > 0 (got fps={fps}, speed={speed})")
    t0 = float(traj.time[0]) if start is None else max(float(start), float(traj.time[0]))
    t1 = float(traj.time[-1]) if end is None else min(float(end), float(traj.time[-1]))
    if t1 < t0:
        raise ExportError(f"empty time range {t0:g}..{t1:g} s "
                          f"(the flight spans {traj.time[0]:g}..{traj.time[-1]:g} s)")
    step = speed / fps
    n = int(math.floor((t1 - t0) / step + 1e-9)) + 1
    return t0 + step * np.arange(n)


def alias_warning(beat_hz: float | None, fps: float, speed: float) -> str | None:
    """A note where the beat phase advances by nearly a whole number of beats per frame."""
    if not beat_hz:
        return None
    phase = beat_hz * speed / fps
    if phase < 0.85 or abs(phase - round(phase)) > 0.15:
        return None
    good = fps / (6.0 * beat_hz)
    return (f"the {beat_hz:.1f} Hz wing beat advances {phase:.2f} beats per frame at speed "
            f"{speed:g} and {fps:g} fps, so it aliases (looks still or slow); "
            f"use --speed {good:.3g} or slower to see it")


# ----------------------------------------------------------------------------- the scene


class _Flight:
    """A compiled model and a way to pose it at any time of the trajectory."""

    def __init__(self, traj, width: int, height: int):
        import mujoco

        self.traj = traj
        self.model = None
        if traj.model_xml.strip():
            self.model = _model_from_xml(traj)
        if self.model is None:
            self.model = mujoco.MjModel.from_xml_string(drawing_mjcf(traj))
            self.mocap = True
        else:
            self.mocap = False
        self._quat = continuous(traj.body_quat)
        self.data = mujoco.MjData(self.model)
        _tune_visual(self.model, width, height)

    def pose(self, t: float) -> None:
        import mujoco

        if self.mocap:
            tt = np.array([t])
            self.data.mocap_pos[:] = lerp(self.traj.time, self.traj.body_pos, tt)[0]
            quat = lerp(self.traj.time, self._quat, tt)[0]
            self.data.mocap_quat[:] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
        else:
            self.data.qpos[:] = qpos_at(self.model, self.traj, t)
        self.data.time = t
        # positions only: no forces, so the engine plugins (air, wings) do not run
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)


def _model_from_xml(traj):
    """The simulated model, or None where it does not compile or does not match the frames."""
    import mujoco

    import tombo.air  # noqa: F401  (loads the engine plugins that the MJCF declares)

    try:
        model = mujoco.MjSpec.from_string(traj.model_xml).compile()
    except Exception as e:  # an MJCF from another version of tombo
        print(f"tombo: note: the trajectory's model does not compile here ({e}); "
              "drawing its geoms instead", file=sys.stderr)
        return None
    if model.nq != traj.qpos.shape[1] or model.nbody - 1 != len(traj.body_names):
        print("tombo: note: the trajectory's model does not match its frames; "
              "drawing its geoms instead", file=sys.stderr)
        return None
    return model


def qpos_at(model, traj, t: float) -> np.ndarray:
    """qpos at time t: hinges and slides interpolated linearly, free and ball quaternions nlerp."""
    import mujoco

    q = lerp(traj.time, traj.qpos, np.array([t]))[0]
    i = int(np.clip(np.searchsorted(traj.time, t, side="right") - 1, 0, len(traj.time) - 1))
    j = min(i + 1, len(traj.time) - 1)
    for jnt in range(model.njnt):
        kind = model.jnt_type[jnt]
        adr = model.jnt_qposadr[jnt]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            adr += 3
        elif kind != mujoco.mjtJoint.mjJNT_BALL:
            continue
        a, b = traj.qpos[i, adr:adr + 4], traj.qpos[j, adr:adr + 4].copy()
        if np.dot(a, b) < 0:
            b = -b
        span = traj.time[j] - traj.time[i]
        w = 0.0 if span <= 0 else float(np.clip((t - traj.time[i]) / span, 0.0, 1.0))
        qq = (1 - w) * a + w * b
        q[adr:adr + 4] = qq / np.linalg.norm(qq)
    return q


_SIZES = {"sphere": 1, "capsule": 2}  # geom_size entries each type reads (box, ellipsoid: 3)


def drawing_mjcf(traj) -> str:
    """An MJCF that draws the trajectory's geoms on mocap bodies above the scene's ground."""
    start = np.asarray(traj.body_pos[0, 0], dtype=float)
    bodies = []
    for b, name in enumerate(traj.body_names):
        geoms = []
        for g in np.flatnonzero(traj.geom_body == b):
            size = traj.geom_size[g][:_SIZES.get(str(traj.geom_type[g]), 3)]
            geoms.append(
                f'<geom type="{traj.geom_type[g]}" size="{_v(size)}" pos="{_v(traj.geom_pos[g])}" '
                f'quat="{_v(traj.geom_quat[g])}" rgba="{_v(traj.geom_rgba[g])}" '
                'contype="0" conaffinity="0"/>')
        bodies.append(f'<body name="{name}" mocap="true" pos="{_v(traj.body_pos[0, b])}" '
                      f'quat="{_v(traj.body_quat[0, b])}">{"".join(geoms)}</body>')
    return f"""<mujoco model="tombo flight">
  <statistic center="{_v(start)}" extent="0.3"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="512" height="512"/>
    <texture name="grid" type="2d" builtin="checker" mark="edge" rgb1="0.25 0.35 0.25"
             rgb2="0.2 0.3 0.2" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="ground" texture="grid" texrepeat="1 1" texuniform="true"
              reflectance="0.1"/>
  </asset>
  <worldbody>
    <light pos="0 0 30" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="ground"
          contype="0" conaffinity="0"/>
    {"".join(bodies)}
  </worldbody>
</mujoco>"""


def _v(values) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(values))


def _tune_visual(model, width: int, height: int) -> None:
    """Room for the frame size, a far plane beyond the ground 10 m below, haze at the horizon."""
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.global_.fovy = FOVY
    extent = float(model.stat.extent)
    model.vis.map.znear = 0.002 / extent          # 2 mm
    model.vis.map.zfar = 400.0 / extent           # 400 m
    model.vis.map.fogstart = 40.0 / extent
    model.vis.map.fogend = 300.0 / extent
    model.vis.rgba.fog[:] = (0.62, 0.72, 0.82, 1.0)
    model.vis.quality.offsamples = max(int(model.vis.quality.offsamples), 4)


# ----------------------------------------------------------------------------- cameras


class _Cameras:
    """Where each camera looks at each time."""

    def __init__(self, traj, kind: str, width: int, height: int):
        if kind not in CAMERAS:
            raise ExportError(f"camera must be one of {', '.join(CAMERAS)}, got {kind!r}")
        self.kind = kind
        self.time = np.asarray(traj.time, dtype=float)
        path = root_path(traj)
        dt = float(np.median(np.diff(self.time))) if len(self.time) > 1 else 1.0
        self.smoothed = smooth(path, int(round(FOLLOW_SMOOTHING / max(dt, 1e-9))))
        planned = planned_path(traj)  # a view of the whole flight shows the path asked for too
        seen = path if planned is None else np.vstack([path, planned[1]])
        lo, hi = seen.min(axis=0), seen.max(axis=0)
        self.center = (lo + hi) / 2
        aspect = width / height
        half_v = math.tan(math.radians(FOVY) / 2)
        half_h = half_v * aspect
        self.track = kind == "follow"
        if kind == "side":
            # looking along +y: x to the right, z up; the whole flight where the dragonfly
            # still spans SIDE_MIN_WIDTH of the frame, else a camera that follows it sideways
            need = max((hi[0] - lo[0]) / 2 / half_h, (hi[2] - lo[2]) / 2 / half_v)
            self.azimuth, self.elevation = 90.0, 0.0
            self.distance = max(1.25 * need + (hi[1] - lo[1]) / 2, 0.5)
            farthest = body_span(traj) / (2 * SIDE_MIN_WIDTH * half_h)
            if self.distance > farthest:
                self.distance, self.track = farthest, True
        elif kind == "fixed":
            radius = float(np.linalg.norm(hi - lo)) / 2
            self.azimuth, self.elevation = AZIMUTH, ELEVATION
            self.distance = max(1.3 * radius / min(half_v, half_h), 0.5)
        else:
            self.azimuth, self.elevation = AZIMUTH, ELEVATION
            self.distance = follow_distance(traj)
        # the dragonfly's apparent width, as a fraction of the frame's, at the view's centre
        self.apparent_width = body_span(traj) / (2 * self.distance * half_h)

    def camera(self, t: float):
        import mujoco

        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        if self.track:
            cam.lookat[:] = lerp(self.time, self.smoothed, np.array([t]))[0]
        else:
            cam.lookat[:] = self.center
        cam.distance = self.distance
        cam.azimuth = self.azimuth
        cam.elevation = self.elevation
        return cam


def follow_distance(traj) -> float:
    """The follow camera's distance [m]: FOLLOW_DISTANCE, or FOLLOW_SPANS body spans for a
    flyer small enough to look lost there (the real-size anax)."""
    return min(FOLLOW_DISTANCE, FOLLOW_SPANS * body_span(traj))


def body_span(traj) -> float:
    """The dragonfly's size [m]: the diameter of its geoms around the root body, at the start."""
    root = np.asarray(traj.body_pos[0, 0], dtype=float)
    reach = [np.linalg.norm(traj.body_pos[0, b] - root) + np.linalg.norm(traj.geom_pos[g])
             + float(np.max(traj.geom_size[g])) for g, b in enumerate(traj.geom_body)]
    return 2 * max(reach, default=0.1)


# ----------------------------------------------------------------------------- the path


def _path_points(traj) -> tuple[np.ndarray, np.ndarray]:
    return _thin(np.asarray(traj.time, dtype=float), root_path(traj))


def _thin(time: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most ~``MAX_PATH_POINTS`` of a path's points, the last kept."""
    stride = max(1, int(math.ceil(len(path) / MAX_PATH_POINTS)))
    keep = np.unique(np.r_[np.arange(0, len(path), stride), len(path) - 1])
    return time[keep], path[keep]


def draw_path(scene, times: np.ndarray, points: np.ndarray, t: float, width_px: float,
              colors=None) -> None:
    """Add the flight path to an mjvScene as lines: the flown part yellow, the rest darker
    (``colors``: another pair, e.g. the planned path's).

    MuJoCo draws mjGEOM_LINE ``width_px`` pixels wide whatever the camera's distance; emission
    keeps the colour flat under the lights.
    """
    import mujoco

    now = lerp(times, points, np.array([t]))[0]
    split = int(np.searchsorted(times, t, side="right"))
    flown = np.vstack([points[:split], now[None]])
    ahead = np.vstack([now[None], points[split:]])
    line = mujoco.mjtGeom.mjGEOM_LINE
    for part, rgba in zip((flown, ahead), colors or (PATH_RGBA, PATH_AHEAD_RGBA), strict=True):
        rgba = np.array(rgba, dtype=np.float32)
        for a, b in zip(part[:-1], part[1:], strict=True):
            if scene.ngeom >= scene.maxgeom:
                return
            if np.linalg.norm(b - a) < 1e-9:
                continue
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, line, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
            mujoco.mjv_connector(geom, line, width_px, a, b)
            geom.emission = 1.0
            geom.specular = 0.0
            scene.ngeom += 1


# ----------------------------------------------------------------------------- output


def write_png(path: str | os.PathLike, image: np.ndarray) -> None:
    """An RGB uint8 (H, W, 3) image as PNG (zlib only)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    h, w = image.shape[:2]
    raw = b"".join(b"\x00" + image[y].tobytes() for y in range(h))

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
    write_bytes(path, data)


def _ffmpeg_writer(path: Path, width: int, height: int, fps: float):
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ExportError(
            f"writing {path.suffix} needs imageio-ffmpeg\n"
            "install it: pip install 'tombo[render]' (or render a .png still)") from None
    common = dict(fps=fps, pix_fmt_in="rgb24", macro_block_size=1, ffmpeg_log_level="error")
    if path.suffix.lower() == ".gif":
        writer = imageio_ffmpeg.write_frames(
            str(path), (width, height), codec="gif", pix_fmt_out="pal8",
            output_params=["-filter_complex",
                           "split[a][b];[a]palettegen=stats_mode=diff[p];"
                           "[b][p]paletteuse=dither=bayer:bayer_scale=4", "-loop", "0"],
            **common)
    else:
        writer = imageio_ffmpeg.write_frames(
            str(path), (width, height), codec="libx264", pix_fmt_out="yuv420p", quality=8,
            output_params=["-movflags", "+faststart"], **common)
    writer.send(None)
    return writer


def wants_inset(cams: _Cameras, inset: bool | None) -> bool:
    """Whether the frames get the close-up inset: ``inset`` where given, else (auto) where a
    camera that does not follow shows the dragonfly narrower than INSET_BELOW of the frame
    (the fixed view of a flight of metres; the side view follows before that)."""
    if inset is not None:
        return bool(inset)
    return not cams.track and cams.apparent_width < INSET_BELOW


def paste_inset(image: np.ndarray, inset: np.ndarray) -> np.ndarray:
    """``image`` with ``inset`` in its lower right corner, INSET_MARGIN px in, framed light."""
    out = np.array(image, dtype=np.uint8, copy=True)
    h, w = out.shape[:2]
    ih, iw = inset.shape[:2]
    b, m = INSET_BORDER, INSET_MARGIN
    y0, x0 = h - m - ih, w - m - iw
    out[y0 - b:y0 + ih + b, x0 - b:x0 + iw + b] = 235
    out[y0:y0 + ih, x0:x0 + iw] = inset
    return out


def _inset_size(width: int, height: int) -> tuple[int, int] | None:
    """The inset's (width, height) in px, even, or None where the frame is too small for one."""
    iw, ih = (int(round(v * INSET_SIZE)) // 2 * 2 for v in (width, height))
    room = 2 * (INSET_MARGIN + INSET_BORDER)
    if iw < 16 or ih < 16 or iw + room > width or ih + room > height:
        return None
    return iw, ih


def _renderer(model, height: int, width: int):
    """MuJoCo's offscreen renderer with room for the path's lines; ExportError saying how to
    get OpenGL where it cannot start."""
    import mujoco

    try:
        return mujoco.Renderer(model, height, width, max_geom=4 * MAX_PATH_POINTS + 500)
    except Exception as e:
        backend = os.environ.get("MUJOCO_GL") or "unset"
        raise ExportError(f"MuJoCo's renderer could not start (MUJOCO_GL={backend}: {e})\n"
                          "install OSMesa (apt-get install libosmesa6), or set MUJOCO_GL to "
                          "osmesa or egl") from None


def render(traj, out: str | os.PathLike, *, camera: str = "follow", fps: float = 30.0,
           width: int = 640, height: int = 480, speed: float = DEFAULT_SPEED,
           start: float | None = None, end: float | None = None, at: float | None = None,
           path: bool = True, progress: bool = True, estimate: bool = False,
           inset: bool | None = None) -> Path:
    """Render a flight to ``out`` (.mp4, .gif, or .png for one still at time ``at``).

    camera: "follow" (close, 0.42 m, smoothed), "fixed" (the whole flight from a fixed point) or
    "side" (the whole flight seen along +y). speed: simulated seconds per video second (default
    1/8: see the module's notes on aliasing). start, end: the simulated time range [s]. at: the
    still's time (default: the middle of the range; a time outside it is an ExportError).
    estimate: render the first frame alone, timed, and say on stderr how long all will take
    (before the rest). inset: a close-up of the dragonfly (the follow camera) in the lower
    right corner, a third of the frame; None (auto): where the fixed view shows it narrower
    than INSET_BELOW of the frame (the real-size anax over a path of metres).
    Returns the written path.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif", ".png"):
        raise ExportError(f"{out}: the output must end in .mp4, .gif or .png")
    width, height = int(width), int(height)
    if suffix == ".mp4":
        width, height = width - width % 2, height - height % 2  # H.264 4:2:0 needs even sizes
    if width < 16 or height < 16 or width > 8192 or height > 8192:
        raise ExportError(f"frame size {width}x{height} out of range (16..8192)")
    if suffix == ".png":
        t0, t1 = frame_times(traj, fps, speed, start, end)[[0, -1]]
        if at is not None and not t0 - 1e-9 <= at <= t1 + 1e-9:
            raise ExportError(f"the still's time {at:g} s is outside {t0:g}..{t1:g} s")
        times = np.array([(t0 + t1) / 2 if at is None else float(np.clip(at, t0, t1))])
    else:
        times = frame_times(traj, fps, speed, start, end)
        note = alias_warning(beat_frequency(traj), fps, speed)
        if note:
            print(f"tombo: note: {note}", file=sys.stderr)
    out.parent.mkdir(parents=True, exist_ok=True)

    choose_gl()
    import mujoco

    flight = _Flight(traj, width, height)
    cams = _Cameras(traj, camera, width, height)
    close = _inset_size(width, height) if wants_inset(cams, inset) else None
    if inset and close is None:
        print(f"tombo: note: a {width}x{height} frame has no room for the close-up inset; "
              "rendering without it", file=sys.stderr)
    path_t, path_p = _path_points(traj)
    planned = planned_path(traj)  # the path a flight was asked to follow (tombo fly): cyan
    planned = None if planned is None else _thin(*planned)
    renderer = _renderer(flight.model, height, width)
    views = [(renderer, cams, height)]
    option = mujoco.MjvOption()
    writer = None
    tmp = out.with_name(out.name + ".part" + out.suffix)
    try:
        if close is not None:  # the close-up inset: its own renderer, of its size
            views.append((_renderer(flight.model, close[1], close[0]),
                          _Cameras(traj, "follow", *close), close[1]))
        for view, _, _ in views:
            view.scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = 1
            view.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        if suffix != ".png":
            writer = _ffmpeg_writer(tmp, width, height, fps)

        def draw(t: float, keep: bool = True) -> None:
            flight.pose(t)
            images = []
            for view, view_cams, view_height in views:
                view.update_scene(flight.data, camera=view_cams.camera(t), scene_option=option)
                if path:
                    width_px = max(1.5, 3.0 * view_height / 480)
                    if planned is not None:
                        draw_path(view.scene, *planned, t, width_px, PLANNED_COLORS)
                    draw_path(view.scene, path_t, path_p, t, width_px)
                images.append(view.render())
            image = images[0] if len(images) == 1 else paste_inset(*images)
            if not keep:
                return
            if writer is None:
                write_png(out, image)
            else:
                writer.send(np.ascontiguousarray(image))

        if estimate and len(times) > 1:  # the first frame, timed: the estimate before the rest
            draw(float(times[0]), keep=False)  # (OpenGL's first draw of the scene sets up
            # what later frames reuse, seconds at times: untimed, not the cost of a frame)
            began = time.perf_counter()
            draw(float(times[0]))
            each = time.perf_counter() - began
            print(f"tombo render: about {duration_text(each * len(times))} for {len(times)} "
                  f"frames (estimated from a one-frame probe, which took {each:.2f} s)",
                  file=sys.stderr, flush=True)
            done = 1
        else:
            done = 0
        with Progress(len(times), "render", unit=" frames", enabled=progress) as bar:
            for k in range(done, len(times)):
                draw(float(times[k]))
                bar.update(k + 1, note=f"t={times[k]:.3f}s")
        if writer is not None:
            writer.close()
            writer = None
            os.replace(tmp, out)
    finally:
        if writer is not None:
            writer.close()
        tmp.unlink(missing_ok=True)
        for view, _, _ in views:
            view.close()
    return out
