"""tombo.export: headless video, glTF (checked by the Khronos validator), the web page (in a real
headless Chromium), the local server, MuJoCo's viewer (under Xvfb) and the command line.

Optional tools skip only where they are genuinely missing (``make setup`` installs them all):
imageio-ffmpeg (video), Node.js with web/node_modules (validator, three.js, playwright-core),
chromium, xvfb-run.
"""

from __future__ import annotations

import base64
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import threading
import urllib.request
import zlib
from pathlib import Path

import numpy as np
import pytest

from conftest import has_gl, needs_gl
from tombo.export import ExportError, gl
from tombo.export import gltf as gltf_mod
from tombo.export.poses import beat_frequency, continuous, nlerp, qmul, qrotate, smooth
from tombo.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
WEB = ROOT / "web"
BEAT_HZ = 35.0


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(autouse=True, scope="module")
def _gl_environment():
    """render() sets MUJOCO_GL and PYOPENGL_PLATFORM for its process: put them back after."""
    saved = {k: os.environ.get(k) for k in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    yield
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> Trajectory:
    """A real 0.4 s flight (35 Hz strokes), frames at 500 fps, saved and loaded back."""
    from tombo import sim, wings
    from tombo.model import build_model_and_xml

    model, xml = build_model_and_xml()
    evaluator = sim.Evaluator(model, 1, threads=1, model_xml=xml)
    result = evaluator.run(wings.constant(model, BEAT_HZ, 1.0, 1.2), 0.4, seed=3, record=[0],
                           frame_dt=0.002)
    path = tmp_path_factory.mktemp("flight") / "flight.npz"
    traj = result.trajectories[0]
    traj.meta.update({"config": {"note": "test"}, "nan": float("nan")})
    traj.save(path)
    return Trajectory.load(path)


@pytest.fixture(scope="module")
def no_xml(flight) -> Trajectory:
    """The same flight without its MJCF: drawn from its own geoms."""
    import dataclasses

    return dataclasses.replace(flight, model_xml="")


def node_tool(package: str) -> str:
    node = shutil.which("node")
    if node is None:
        pytest.skip("Node.js is not installed")
    if not (WEB / "node_modules" / package).is_dir():
        pytest.skip(f"web/node_modules/{package} is missing (make setup runs npm ci in web/)")
    return node


def browser() -> str:
    for name in (os.environ.get("CHROMIUM"), "chromium", "chromium-browser", "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    pytest.skip("no chromium (apt-get install chromium)")


# ----------------------------------------------------------------------------- helpers


def read_png(data: bytes) -> np.ndarray:
    """A minimal PNG decoder: 8-bit RGB or RGBA, not interlaced (what Chromium writes)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
    w, h, depth, color, _, _, interlace = header
    assert depth == 8 and color in (2, 6) and interlace == 0
    bpp = 3 if color == 2 else 4
    raw = zlib.decompress(idat)
    stride = w * bpp
    out = np.zeros((h, stride), dtype=np.int32)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        kind = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        if kind == 0:
            cur = line
        elif kind == 2:
            cur = (line + prev) & 255
        else:
            cur = np.zeros(stride, dtype=np.int32)
            for x in range(stride):
                a = cur[x - bpp] if x >= bpp else 0
                b = prev[x]
                c = prev[x - bpp] if x >= bpp else 0
                if kind == 1:
                    pred = a
                elif kind == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[x] = (line[x] + pred) & 255
        out[y] = cur
        prev = cur
    return out.reshape(h, w, bpp)[..., :3].astype(np.uint8)


def read_glb(data: bytes) -> tuple[dict, bytes]:
    magic, version, length = struct.unpack("<4sII", data[:12])
    assert magic == b"glTF" and version == 2 and length == len(data)
    n, kind = struct.unpack("<I4s", data[12:20])
    assert kind == b"JSON"
    doc = json.loads(data[20:20 + n])
    m, kind = struct.unpack("<I4s", data[20 + n:28 + n])
    assert kind == b"BIN\x00"
    return doc, data[28 + n:28 + n + m]


def accessor(doc: dict, blob: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    assert "byteStride" not in view
    dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    values = np.frombuffer(blob, dtype, acc["count"] * width, start)
    return values.reshape(acc["count"], width) if width > 1 else values


def rot_xyzw(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate v by a glTF (x, y, z, w) quaternion (independent of tombo's conversion code)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def z_up_to_y_up(p: np.ndarray) -> np.ndarray:
    return np.array([p[0], p[2], -p[1]])


# ----------------------------------------------------------------------------- poses


def test_quaternion_helpers():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=3)
    # rotation composes as the product
    np.testing.assert_allclose(qrotate(qmul(q[0], q[1]), v), qrotate(q[0], qrotate(q[1], v)),
                               atol=1e-12)
    flips = q * np.where(rng.random(50) < 0.5, -1, 1)[:, None]
    c = continuous(flips)
    assert np.all(np.sum(c[1:] * c[:-1], axis=1) >= 0)
    np.testing.assert_allclose(np.abs(np.sum(c * q, axis=1)), 1.0, atol=1e-12)
    # nlerp at the frames returns the frames (up to sign), between them a unit quaternion
    t = np.arange(50.0)
    got = nlerp(t, q, t)
    np.testing.assert_allclose(np.abs(np.sum(got * q, axis=1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(nlerp(t, q, t + 0.3), axis=1), 1.0, atol=1e-12)
    # the follow camera's smoothing keeps straight lines and the ends, and averages a wobble out
    line = np.outer(np.arange(20.0), [1.0, -2.0, 0.5]) + 3
    np.testing.assert_allclose(smooth(line, 7), line, atol=1e-12)
    wobble = line + (-1.0) ** np.arange(20)[:, None]
    assert np.abs(smooth(wobble, 7) - line)[3:-3].max() < 0.2


def test_beat_frequency_and_frame_times(flight):
    from tombo.export.video import alias_warning, frame_times

    assert beat_frequency(flight) == pytest.approx(BEAT_HZ, abs=2.5)
    times = frame_times(flight, fps=30, speed=1 / 8)
    np.testing.assert_allclose(np.diff(times), 1 / 240)
    assert times[0] == flight.time[0] and times[-1] <= flight.time[-1]
    # 20-40 Hz at 1/8 speed: 1/12..1/6 beat per frame, no warning; real time aliases
    for hz in (20, 30, 40):
        assert alias_warning(hz, 30, 1 / 8) is None
    assert "aliases" in alias_warning(30, 30, 1.0)
    with pytest.raises(ExportError):
        frame_times(flight, fps=30, speed=1 / 8, start=5.0)


# ----------------------------------------------------------------------------- OpenGL choice


def test_choose_gl_respects_the_user_and_explains_failure(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setenv("PYOPENGL_PLATFORM", "osmesa")
    assert gl.choose_gl() == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(gl, "candidates", lambda: [])
    monkeypatch.setattr(gl, "bound_backend", lambda: None)
    with pytest.raises(gl.GLUnavailable) as e:
        gl.choose_gl()
    lines = str(e.value).splitlines()
    assert len(lines) == 2 and "apt-get install libosmesa6" in lines[1]


@pytest.mark.slow  # (a subprocess that starts OpenGL)
def test_choose_gl_before_mujoco_is_imported():
    """Loaded by file path (no tombo, no mujoco), it sets the environment mujoco then reads."""
    needs_gl()
    code = f"""
import importlib.util, os, sys
spec = importlib.util.spec_from_file_location("glchoice", {str(Path(gl.__file__))!r})
m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)
backend = m.choose_gl()
assert "mujoco" not in sys.modules
import mujoco
x = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
r = mujoco.Renderer(x, 32, 32)
r.update_scene(mujoco.MjData(x)); img = r.render(); r.close()
print(backend, os.environ["MUJOCO_GL"], img.shape)
"""
    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    backend, chosen, _ = proc.stdout.split(maxsplit=2)
    assert backend == chosen and backend in gl.HEADLESS


# ----------------------------------------------------------------------------- video


def _yellow(image: np.ndarray) -> int:
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return int(np.sum((r > 200) & (g > 160) & (b < 90)))


@pytest.mark.slow
def test_png_stills_show_the_dragonfly_the_path_and_the_beat(flight, no_xml, tmp_path):
    needs_gl()
    from tombo.export.video import render

    kw = dict(width=200, height=150, progress=False)
    half_beat = 0.5 / BEAT_HZ
    a = render(flight, tmp_path / "a.png", at=0.2, **kw)
    b = render(flight, tmp_path / "b.png", at=0.2 + half_beat, **kw)
    c = render(flight, tmp_path / "c.png", at=0.2, path=False, **kw)
    d = render(no_xml, tmp_path / "d.png", at=0.2, **kw)
    ia, ib, ic, id_ = (read_png(p.read_bytes()) for p in (a, b, c, d))
    assert ia.shape == (150, 200, 3) and ia.std() > 10
    assert _yellow(ia) > 15 and _yellow(ic) == 0           # the path, and only with path=True
    centre = (slice(40, 110), slice(50, 150))
    # the follow camera keeps the dragonfly in the middle: half a beat later the wings moved
    assert np.abs(ia[centre].astype(int) - ib[centre].astype(int)).mean() > 2
    # drawing from the geoms (no MJCF) gives the same picture
    assert np.abs(ia.astype(int) - id_.astype(int)).mean() < 2
    for camera in ("fixed", "side"):
        img = read_png(render(flight, tmp_path / f"{camera}.png", camera=camera, **kw)
                       .read_bytes())
        assert _yellow(img) > 20


@pytest.mark.slow
def test_mp4_and_gif(flight, tmp_path):
    needs_gl()
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from tombo.export.video import render

    out = render(flight, tmp_path / "clip.mp4", width=96, height=64, start=0.1, end=0.15,
                 progress=False)
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(64, 96, 3) for f in reader]
    assert meta["size"] == (96, 64) and meta["fps"] == 30
    assert len(frames) == 13                                  # 0.05 s at 1/240 s per frame
    video = np.array(frames, dtype=int)
    steps = np.abs(np.diff(video, axis=0)).mean(axis=(1, 2, 3))
    assert min(steps) > 0.2                                   # every frame moves: no aliasing
    gif = render(flight, tmp_path / "clip.gif", width=64, height=48, start=0.1, end=0.12,
                 progress=False)
    iio = pytest.importorskip("imageio.v3")
    assert iio.imread(gif, index=None).shape[:3] == (5, 48, 64)
    assert not list(tmp_path.glob("*.part*"))


def _stretched(traj, metres: float = 8.0):
    """The flight carried ``metres`` along x (drawn from its geoms): a view of the whole
    flight then shows the dragonfly small."""
    import dataclasses

    ramp = np.linspace(0.0, metres, len(traj.time))[:, None, None] * np.array([1.0, 0.0, 0.0])
    return dataclasses.replace(traj, model_xml="", body_pos=traj.body_pos + ramp)


def _with_meta(traj, **meta):
    import dataclasses

    return dataclasses.replace(traj, meta={**traj.meta, **meta})


def test_inset_where_the_whole_flight_shows_the_dragonfly_small(flight):
    from tombo.export import video

    def cams(traj, kind):
        return video._Cameras(traj, kind, 640, 480)

    half_h = math.tan(math.radians(video.FOVY) / 2) * 640 / 480
    far = cams(_stretched(flight), "fixed")
    # apparent width = span / (visible width at the distance), the pinhole closed form
    assert far.apparent_width == pytest.approx(
        video.body_span(flight) / (2 * far.distance * half_h), rel=1e-12)
    assert far.apparent_width < video.INSET_BELOW and video.wants_inset(far, None)
    assert not video.wants_inset(far, False)
    near = cams(flight, "fixed")            # 0.4 s of flight: the dragonfly fills the view
    assert near.apparent_width > video.INSET_BELOW and not video.wants_inset(near, None)
    assert video.wants_inset(near, True)
    assert not video.wants_inset(cams(_stretched(flight), "follow"), None)  # it is the close-up
    # a fixed view frames the path asked for as well as the one flown
    planned = {"t": [0.0, 1.0], "points": [[-30.0, 0.0, 10.0], [30.0, 0.0, 10.0]]}
    with_plan = cams(_with_meta(flight, planned_path=planned), "fixed")
    assert with_plan.distance > 10 * near.distance and with_plan.center[0] == pytest.approx(0.0)


def test_paste_inset_frames_it_in_the_lower_right_corner():
    from tombo.export import video

    image = np.zeros((240, 320, 3), np.uint8)
    size = video._inset_size(320, 240)
    assert size == (106, 80)                 # a third, even
    inset = np.full((size[1], size[0], 3), 7, np.uint8)
    out = video.paste_inset(image, inset)
    m, b = video.INSET_MARGIN, video.INSET_BORDER
    assert (out[240 - m - 80:240 - m, 320 - m - 106:320 - m] == 7).all()
    assert (out[240 - m - 80 - b, 320 - m - 106 - b:320 - m + b] == 235).all()  # the frame
    assert (out[240 - m + b - 1, 320 - m - 106:320 - m] == 235).all()
    rest = np.ones(out.shape[:2], bool)
    rest[240 - m - 80 - b:240 - m + b, 320 - m - 106 - b:320 - m + b] = False
    assert (out[rest] == 0).all() and (image == 0).all()   # the rest untouched, the input too
    assert video._inset_size(40, 30) is None   # no room


@pytest.mark.slow
def test_inset_is_the_follow_camera_in_the_corner(flight, tmp_path):
    needs_gl()
    from tombo.export import video

    far = _stretched(flight)
    kw = dict(at=0.2, progress=False)
    with_inset = read_png(video.render(far, tmp_path / "a.png", camera="fixed", width=320,
                                       height=240, **kw).read_bytes()).astype(int)
    without = read_png(video.render(far, tmp_path / "b.png", camera="fixed", width=320,
                                    height=240, inset=False, **kw).read_bytes()).astype(int)
    close = read_png(video.render(far, tmp_path / "c.png", camera="follow", width=106,
                                  height=80, **kw).read_bytes()).astype(int)
    m = video.INSET_MARGIN
    box = (slice(240 - m - 80, 240 - m), slice(320 - m - 106, 320 - m))
    assert np.abs(with_inset[box] - close).mean() < 1       # the close-up, as rendered alone
    assert np.abs(with_inset[box] - without[box]).mean() > 10
    outside = np.ones((240, 320), bool)
    outside[240 - m - 82:240 - m + 2, 320 - m - 108:320 - m + 2] = False
    assert (with_inset[outside] == without[outside]).all()  # the rest of the frame the same


def test_render_refuses_bad_requests(flight, tmp_path):
    from tombo.export.video import render

    with pytest.raises(ExportError, match=r"\.mp4, \.gif or \.png"):
        render(flight, tmp_path / "x.avi")
    with pytest.raises(ExportError, match="camera"):
        needs_gl()
        render(flight, tmp_path / "x.png", camera="top", progress=False)


# ----------------------------------------------------------------------------- glTF


def test_gltf_structure_and_round_trip(flight, tmp_path):
    out = gltf_mod.export_gltf(flight, tmp_path / "flight.glb")
    doc, blob = read_glb(out.read_bytes())
    names = list(flight.body_names)
    nodes = doc["nodes"]
    assert [n["name"] for n in nodes[:len(names)]] == names
    assert doc["scenes"][0]["nodes"][:len(names)] == list(range(len(names)))
    assert doc["scenes"][0]["extras"]["tombo"]["seed"] == flight.meta["seed"]
    assert doc["asset"]["extras"]["tombo"]["nan"] is None
    # geoms: children of their bodies, with meshes and local transforms
    kids = [c for i in range(len(names)) for c in nodes[i].get("children", [])]
    assert len(kids) == len(flight.geom_type)
    assert all("mesh" in nodes[k] for k in kids)
    assert not any("matrix" in n for n in nodes)
    # the path: a yellow LINE_STRIP through the root's positions
    path = next(m for m in doc["meshes"] if m["name"] == "flight_path")["primitives"][0]
    assert path["mode"] == 3
    colour = doc["materials"][path["material"]]["pbrMetallicRoughness"]["baseColorFactor"]
    assert colour[0] > 0.9 and colour[1] > 0.6 and colour[2] < 0.05
    points = accessor(doc, blob, path["attributes"]["POSITION"])
    np.testing.assert_allclose(points[10], z_up_to_y_up(flight.body_pos[10, 0]), atol=1e-6)
    # the animation: LINEAR, TRS channels, keys at the frames equal to the simulated poses
    anim = doc["animations"][0]
    assert {s["interpolation"] for s in anim["samplers"]} == {"LINEAR"}
    times = accessor(doc, blob, anim["samplers"][0]["input"])
    np.testing.assert_allclose(times, flight.time - flight.time[0], atol=1e-6)
    v = np.array([0.3, -0.5, 0.8])
    for ch in anim["channels"]:
        i, kind = ch["target"]["node"], ch["target"]["path"]
        values = accessor(doc, blob, anim["samplers"][ch["sampler"]]["output"])
        assert len(values) == len(flight.time)
        for k in (0, 1, len(values) // 2, len(values) - 1):
            if kind == "translation":
                np.testing.assert_allclose(values[k], z_up_to_y_up(flight.body_pos[k, i]),
                                           atol=1e-6)
            else:
                assert kind == "rotation"
                # geoms keep their body-local coordinates: the node's rotation of a local
                # vector is MuJoCo's rotation of it, then the axis conversion
                want = z_up_to_y_up(qrotate(flight.body_quat[k, i], v))
                np.testing.assert_allclose(rot_xyzw(values[k].astype(float), v), want,
                                           atol=1e-6)
        if kind == "rotation":
            assert np.all(np.sum(values[1:] * values[:-1], axis=1) >= 0)  # sign continuity
            np.testing.assert_allclose(np.linalg.norm(values, axis=1), 1.0, atol=1e-6)
            np.testing.assert_allclose(nodes[i]["rotation"], values[0], atol=1e-7)


def test_gltf_resampled_keys(flight):
    doc, blob = read_glb(gltf_mod.gltf_bytes(flight, fps=100))
    anim = doc["animations"][0]
    times = accessor(doc, blob, anim["samplers"][0]["input"])
    np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-6)
    ch = next(c for c in anim["channels"] if c["target"] == {"node": 0, "path": "translation"})
    values = accessor(doc, blob, anim["samplers"][ch["sampler"]]["output"])
    # every 5th trajectory frame (500 fps) is a key at 100 fps
    for k in (0, 7, len(values) - 1):
        np.testing.assert_allclose(values[k], z_up_to_y_up(flight.body_pos[5 * k, 0]),
                                   atol=1e-6)


@pytest.mark.slow  # (the Khronos validator in Node.js: make test runs it, make test-fast skips it)
def test_gltf_passes_the_khronos_validator(flight, tmp_path):
    node = node_tool("gltf-validator")
    for fps in (None, 60):
        out = gltf_mod.export_gltf(flight, tmp_path / f"flight{fps}.glb", fps=fps)
        proc = subprocess.run([node, str(WEB / "validate.mjs"), str(out)], capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        issues = json.loads(proc.stdout)["issues"]
        assert issues["numErrors"] == 0, issues["messages"]
        assert issues["numWarnings"] == 0, issues["messages"]


# ----------------------------------------------------------------------------- web page


def test_html_is_self_contained(flight, tmp_path):
    node_tool("three")
    from tombo.export.web import export_html

    out = export_html(flight, tmp_path / "flight.html")
    text = out.read_text()
    assert "<script src" not in text and "http://" not in text.split("<script")[0]
    assert 'type="importmap"' in text
    imports = json.loads(text.split('<script type="importmap">')[1].split("</script>")[0])
    assert {"three", "three/addons/loaders/GLTFLoader.js",
            "three/addons/controls/OrbitControls.js"} <= set(imports["imports"])
    for url in imports["imports"].values():
        src = base64.b64decode(url.split(",", 1)[1]).decode()
        assert "from '../" not in src and "from './" not in src     # all rewritten
    data = json.loads(text.split('id="tombo-data">')[1].split("</script>")[0])
    assert base64.b64decode(data["glb"]) == gltf_mod.gltf_bytes(flight)
    assert data["meta"]["seed"] == str(flight.meta["seed"])        # beyond 2**53: a string


def test_html_without_three_says_how_to_install(flight, tmp_path, monkeypatch):
    from tombo.export import web

    monkeypatch.setattr(web, "web_dir", lambda: tmp_path / "nowhere")
    monkeypatch.delenv("TOMBO_THREE_DIR", raising=False)
    with pytest.raises(ExportError, match="make setup"):
        web.export_html(flight, tmp_path / "x.html")


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_page_in_headless_chromium(flight, tmp_path):
    node = node_tool("playwright-core")
    node_tool("three")
    exe = browser()
    from tombo.export.web import export_html

    page = export_html(flight, tmp_path / "flight.html")
    shot = tmp_path / "page.png"
    proc = subprocess.run([node, str(WEB / "check_page.mjs"), str(page), str(shot), exe],
                          capture_output=True, text=True, timeout=150)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["errors"] == [], report
    assert report["webgl"], "no WebGL2 context"
    assert report["timeBefore"] == 0 and report["timeAfter"] > 0.05 and report["playing"]
    image = read_png(shot.read_bytes())
    assert image.std() > 15 and len(np.unique(image.reshape(-1, 3), axis=0)) > 200
    assert _yellow(image) > 30                                    # the path


@pytest.mark.slow  # seconds: make test runs it, make test-fast skips it
def test_serve_prints_the_address_and_serves(flight, tmp_path):
    node_tool("three")
    from tombo.export.web import export_html, make_server

    page = export_html(flight, tmp_path / "flight.html")
    httpd, url = make_server(page, port=0)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        assert url.startswith("http://127.0.0.1:") and url.endswith("/flight.html")
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and r.read() == page.read_bytes()
    finally:
        httpd.shutdown()
        httpd.server_close()
    with pytest.raises(ExportError, match="another port"):
        busy, _ = make_server(page, port=0)
        try:
            make_server(page, port=busy.server_address[1])
        finally:
            busy.server_close()
    # serve(): the address on stdout, then the page (a trajectory is exported on the fly)
    npz = tmp_path / "f.npz"
    flight.save(npz)
    proc = subprocess.Popen([sys.executable, "-c",
                             f"from tombo.export import serve; serve({str(npz)!r}, port=0)"],
                            stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("serving http://127.0.0.1:"), line
        with urllib.request.urlopen(line.split()[1], timeout=10) as r:
            assert b"tombo-data" in r.read()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


# ----------------------------------------------------------------------------- MuJoCo's viewer


def test_play_without_display_says_so(flight, monkeypatch):
    from tombo.export.replay import play

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform.startswith("linux"):
        with pytest.raises(ExportError, match="no display"):
            play(flight)


@pytest.mark.slow
def test_play_in_a_virtual_display(flight, tmp_path):
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        pytest.skip("no xvfb-run (apt-get install xvfb xauth)")
    npz = tmp_path / "f.npz"
    flight.save(npz)
    code = f"""
import threading, time
import mujoco.viewer
from tombo.export import replay
from tombo.trajectory import Trajectory
launch = mujoco.viewer.launch_passive
seen = {{}}
def spy(*a, **k):
    v = launch(*a, **k)
    def close():  # the most path geoms seen within 20 s, read under the viewer's lock (the
        # replay clears and redraws them each frame; a loaded machine may draw late)
        seen["ngeom"], end = 0, time.monotonic() + 20.0
        while seen["ngeom"] <= 10 and time.monotonic() < end:
            time.sleep(0.1)
            with v.lock():
                seen["ngeom"] = max(seen["ngeom"], v.user_scn.ngeom)
        v.close()
    threading.Thread(target=close, daemon=True).start()
    return v
mujoco.viewer.launch_passive = spy
replay.play(Trajectory.load({str(npz)!r}), speed=0.5)
print("path geoms", seen["ngeom"])
"""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    proc = subprocess.run([xvfb, "-a", "-s", "-screen 0 800x600x24", sys.executable, "-c", code],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert int(proc.stdout.split()[-1]) > 10


# ----------------------------------------------------------------------------- command line


def _cli(*argv) -> int:
    from tombo.cli import main

    return main(list(argv))


def test_cli_commands(flight, tmp_path, capsys):
    npz = tmp_path / "f.npz"
    flight.save(npz)
    assert _cli("export", str(npz), "-o", str(tmp_path / "f.glb"), "--fps", "50") == 0
    assert read_glb((tmp_path / "f.glb").read_bytes())[0]["asset"]["version"] == "2.0"
    assert _cli("export", str(npz), "-o", str(tmp_path / "f.obj")) == 2
    assert "must end in .glb" in capsys.readouterr().err
    assert _cli("render", str(tmp_path / "missing.npz"), "-o", str(tmp_path / "x.png")) == 2
    assert "no such file" in capsys.readouterr().err
    if has_gl():
        assert _cli("render", str(npz), "-o", str(tmp_path / "s.png"), "--size", "64x48",
                    "--quiet") == 0
        assert read_png((tmp_path / "s.png").read_bytes()).shape == (48, 64, 3)
    assert _cli("render", str(npz), "-o", "x.png", "--size", "big") == 2  # (argparse's error)
    assert "--size must be WIDTHxHEIGHT" in capsys.readouterr().err
