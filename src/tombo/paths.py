"""Flight paths: time-parametrised points to fly along (beyond the seed).

    path = paths.load("eight.csv", max_speed=3.0)     # or .json
    position, velocity = path.at(np.array([0.0, 0.5]))  # seconds from the path's start
    guide = paths.Guide.sample([path], dt=0.01, seconds=path.duration)
    guide(0.5)                      # (1, 9): the point, its velocity, its velocity AHEAD s on

A path file is either a CSV with a header line naming the columns ``t,x,y,z`` (seconds and
metres, world frame: z up, the ground at z = 0) and one point per line, or JSON
``{"points": [[t, x, y, z], ...]}``. The times must increase; the flight starts at the first
point at the first time. Between the points the path is a cubic Hermite curve through them with
the Catmull-Rom tangents of the time parametrisation (at point i the velocity is
(p[i+1] - p[i-1]) / (t[i+1] - t[i-1]); at the ends, that of the end segment): a path with a
continuous velocity, which a flyer can follow and whose tangent the ``path`` observations show.
A point that repeats its neighbour (the same x, y, z at two times) is a hold in a path file: the
path stops there, its velocity 0 at both ends of the held segment (``FlightPath.stops``).
Before the first time the path is its first point, after the last time its last point, at rest.

A path is checked whole before any work: fewer than ``MIN_POINTS`` points, a line that is not
four finite numbers, a time that does not increase, or (where a ``max_speed`` is given) a
segment faster than it is a :class:`PathError` naming the line (CSV) or the point (JSON, from 0)
and the fix. The speed of a segment is its straight-line length over its time, a lower bound of
the speed the flyer needs along it.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path as FilePath

import numpy as np

from tombo import observations

MIN_POINTS = 2
COLUMNS = ("t", "x", "y", "z")
SPEED_SLACK = 1e-3  # a segment up to 0.1 % over the limit passes (the file's rounding)
MAX_BYTES = 64 << 20  # a path file larger than this is not a path (refused before reading)


class PathError(ValueError):
    """A path file that cannot be flown: the message names the line or point and the fix."""


@dataclasses.dataclass(frozen=True)
class FlightPath:
    """Points ``points`` (N, 3) [m] at times ``t`` (N,) [s], increasing; ``name`` says where
    they came from (for messages)."""

    t: np.ndarray
    points: np.ndarray
    name: str = "path"
    stops: bool = False
    """True: the path stops at each point that repeats its neighbour (a hold: a hover leg, a
    start held), its velocity 0 at both ends of the held segment, so that the point stands
    still throughout the hold; False: the Catmull-Rom tangents there too, with which a held
    segment between moving ones swings out and back (module docstring)."""

    def __post_init__(self):
        t = np.asarray(self.t, dtype=np.float64)
        p = np.asarray(self.points, dtype=np.float64)
        if t.ndim != 1 or p.shape != (len(t), 3):
            raise PathError(f"{self.name}: times (N,) and points (N, 3) expected, got "
                            f"{t.shape} and {p.shape}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "_tangents", _tangents(t, p, self.stops))

    @property
    def duration(self) -> float:
        """Seconds from the first point to the last."""
        return float(self.t[-1] - self.t[0])

    @property
    def start(self) -> np.ndarray:
        return self.points[0].copy()

    def speeds(self) -> np.ndarray:
        """Each segment's straight-line speed [m/s] (N - 1,)."""
        return np.linalg.norm(np.diff(self.points, axis=0), axis=1) / np.diff(self.t)

    def heading(self) -> float:
        """The start's heading [rad from world x towards y]: the direction of the path's first
        horizontal motion (its first point that lies off the start horizontally; 0 for a path
        that only climbs or sinks)."""
        d = self.points[:, :2] - self.points[0, :2]
        moved = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) > 1e-9)
        if len(moved) == 0:
            return 0.0
        x, y = d[moved[0]]
        return float(np.arctan2(y, x))

    def at(self, seconds) -> tuple[np.ndarray, np.ndarray]:
        """Position (M, 3) and velocity (M, 3) at ``seconds`` (M,) from the path's start."""
        s = np.atleast_1d(np.asarray(seconds, dtype=np.float64)) + self.t[0]
        t, p, m = self.t, self.points, self._tangents
        i = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2)
        h = t[i + 1] - t[i]
        u = np.clip((s - t[i]) / h, 0.0, 1.0)[:, None]
        u2, u3 = u * u, u * u * u
        h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
        pos = h00 * p[i] + h10 * h[:, None] * m[i] + h01 * p[i + 1] + h11 * h[:, None] * m[i + 1]
        d00, d10, d01, d11 = 6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u
        vel = (d00 * p[i] + d01 * p[i + 1]) / h[:, None] + d10 * m[i] + d11 * m[i + 1]
        outside = (s < t[0]) | (s > t[-1])
        vel[outside] = 0.0
        return pos, vel


def held(points: np.ndarray) -> np.ndarray:
    """(N - 1,) which segments of ``points`` (N, 3) hold: point i equal to point i + 1 (a
    hover leg, a start held; ``FlightPath.stops``)."""
    return np.all(points[1:] == points[:-1], axis=1)


def _tangents(t: np.ndarray, p: np.ndarray, stops: bool = False) -> np.ndarray:
    """Catmull-Rom velocities of the time parametrisation (module docstring), (N, 3); with
    ``stops``, 0 at each point equal to a neighbour (``FlightPath.stops``)."""
    m = np.empty_like(p)
    if len(t) < 2:
        return np.zeros_like(p)
    m[0] = (p[1] - p[0]) / (t[1] - t[0])
    m[-1] = (p[-1] - p[-2]) / (t[-1] - t[-2])
    m[1:-1] = (p[2:] - p[:-2]) / (t[2:] - t[:-2])[:, None]
    if stops:
        holds = held(p)
        m[np.r_[holds, False] | np.r_[False, holds]] = 0.0
    return m


def check(t: np.ndarray, points: np.ndarray, where: list[str], name: str,
          max_speed: float | None = None, why: str = "") -> FlightPath:
    """The path of ``t`` and ``points``, checked (module docstring); ``where[i]`` names point
    i in messages ("line 3", "point 2"); ``why`` says where ``max_speed`` comes from."""
    if len(t) < MIN_POINTS:
        raise PathError(f"{name}: {len(t)} point(s); a path needs at least {MIN_POINTS} "
                        "(t,x,y,z each)\nadd points, the first where the flight starts")
    steps = np.diff(t)
    bad = np.flatnonzero(~(steps > 0))
    if len(bad):
        i = int(bad[0]) + 1
        raise PathError(f"{name}, {where[i]}: time {t[i]:g} s does not increase (after "
                        f"{t[i - 1]:g} s at {where[i - 1]})\nthe times must increase strictly")
    path = FlightPath(t, points, name, stops=True)
    if max_speed is not None:
        speeds = path.speeds()
        fast = np.flatnonzero(speeds > max_speed * (1.0 + SPEED_SLACK))
        if len(fast):
            i = int(fast[0])
            need = np.linalg.norm(points[i + 1] - points[i]) / max_speed
            raise PathError(
                f"{name}, {where[i]} to {where[i + 1]}: {speeds[i]:.4g} m/s, faster than "
                f"{max_speed:g} m/s{why}\ngive that segment at least {need:.4g} s (move its "
                "times apart)")
    return path


def parse_csv(text: str, name: str = "path.csv", max_speed: float | None = None,
              why: str = "") -> FlightPath:
    """A path from CSV text with the header ``t,x,y,z`` (module docstring)."""
    rows = [(n, r) for n, r in enumerate(csv.reader(io.StringIO(text)), start=1)
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise PathError(f"{name}: empty; a path is a header line t,x,y,z and a point per line")
    line, header = rows[0]
    if tuple(c.strip().lower() for c in header) != COLUMNS:
        raise PathError(f"{name}, line {line}: the header must be t,x,y,z, got "
                        f"{','.join(header)!r}\nthe first line names the columns: t,x,y,z "
                        "(seconds, metres)")
    values, where = [], []
    for line, row in rows[1:]:
        try:
            v = [float(c) for c in row]
        except ValueError:
            v = []
        if len(v) != 4 or not np.isfinite(v).all():
            raise PathError(f"{name}, line {line}: {','.join(row)!r} is not four finite numbers "
                            "t,x,y,z\nfix or remove that line")
        values.append(v)
        where.append(f"line {line}")
    a = np.array(values, dtype=np.float64).reshape(-1, 4)
    return check(a[:, 0], a[:, 1:], where, name, max_speed, why)


def parse_json(text: str, name: str = "path.json", max_speed: float | None = None,
               why: str = "") -> FlightPath:
    """A path from JSON text ``{"points": [[t, x, y, z], ...]}`` (module docstring)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise PathError(f"{name}: not valid JSON ({e.msg} at line {e.lineno})\n"
                        'a JSON path is {"points": [[t, x, y, z], ...]}') from None
    if not isinstance(data, dict) or not isinstance(data.get("points"), list):
        raise PathError(f'{name}: no "points" list\na JSON path is '
                        '{"points": [[t, x, y, z], ...]}')
    values, where = [], []
    for i, point in enumerate(data["points"]):
        ok = (isinstance(point, list) and len(point) == 4 and
              all(isinstance(v, int | float) and not isinstance(v, bool) for v in point))
        if not ok or not np.isfinite(point).all():
            raise PathError(f"{name}, point {i}: {json.dumps(point)} is not four finite numbers "
                            "[t, x, y, z]\nfix or remove that point (points count from 0)")
        values.append([float(v) for v in point])
        where.append(f"point {i}")
    a = np.array(values, dtype=np.float64).reshape(-1, 4)
    return check(a[:, 0], a[:, 1:], where, name, max_speed, why)


def load(path, max_speed: float | None = None, why: str = "") -> FlightPath:
    """The path in the file ``path`` (.csv or .json), checked; PathError naming the problem."""
    path = FilePath(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".json"):
        raise PathError(f"--path {path}: the name must end in .csv or .json (t,x,y,z points)")
    try:
        if path.stat().st_size > MAX_BYTES:
            raise PathError(f"{path}: {path.stat().st_size / 1e6:.0f} MB is too large for a path "
                            f"(at most {MAX_BYTES >> 20} MiB)")
        text = path.read_text()
    except FileNotFoundError:
        raise PathError(f"path file {path} not found") from None
    except IsADirectoryError:
        raise PathError(f"--path {path} is a directory; give a .csv or .json file") from None
    except UnicodeDecodeError:
        raise PathError(f"{path}: not a text file; a path is CSV (t,x,y,z) or JSON") from None
    except OSError as e:
        raise PathError(f"cannot read {path} ({e.strerror or e})") from None
    parse = parse_csv if suffix == ".csv" else parse_json
    return parse(text, str(path), max_speed, why)


@dataclasses.dataclass(frozen=True)
class Guide:
    """Each simulation's path sampled at the control steps: ``position`` and ``velocity``
    (N, M, 3) at times ``k dt``, k = 0..M-1, sampled ``observations.AHEAD`` s past the flight's
    end. Called with a time t it gives (N, 9): the point and its velocity at the sample nearest
    t, and the velocity ``observations.AHEAD`` s later (``tombo.sim``'s moving target; the
    ``*_ahead`` observation sets read the last three)."""

    dt: float
    position: np.ndarray
    velocity: np.ndarray

    @classmethod
    def sample(cls, paths, dt: float, seconds: float) -> Guide:
        times = np.arange(int(round((seconds + observations.AHEAD) / dt)) + 2) * dt
        sampled = [p.at(times) for p in paths]
        return cls(float(dt), np.stack([s[0] for s in sampled]),
                   np.stack([s[1] for s in sampled]))

    def __len__(self) -> int:
        return self.position.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        last = self.position.shape[1] - 1
        k = min(int(round(t / self.dt)), last)
        ahead = min(int(round((t + observations.AHEAD) / self.dt)), last)
        return np.concatenate([self.position[:, k], self.velocity[:, k],
                               self.velocity[:, ahead]], axis=1)

    def take(self, rows: np.ndarray) -> Guide:
        """The guide of the simulations ``rows`` (repeated rows allowed)."""
        return Guide(self.dt, self.position[rows], self.velocity[rows])


# ----------------------------------------------------------------------------- random paths

def random_paths(rng: np.random.Generator, n: int, seconds: float, start, *,
                 speed: tuple[float, float] = (0.0, 1.0), climb: float = 0.3,
                 leg_seconds: tuple[float, float] = (2.0, 5.0),
                 turn: float = np.pi, settle: float = 1.0, hover: float = 0.0,
                 arcs: bool = False, stops: bool = False) -> list[FlightPath]:
    """``n`` random waypoint sequences from ``start`` (x, y, z) [m], each ``seconds`` long
    (training under variation, the ``pilot`` preset): legs of uniform random length in
    ``leg_seconds``, each at a speed uniform in ``speed`` [m/s] along a heading that turns by
    up to +-``turn`` rad from the last leg's (the first leg's heading uniform), climbing or
    sinking at a rate uniform in +-``climb`` m/s, after ``settle`` s at the start (the path
    holds the start point, then speeds up smoothly; a leg of speed 0 is a hover at a point).
    Interpolated as any path (module docstring).

    ``hover``: the chance that a leg holds its start point instead (speed and climb 0, the
    heading kept for the next leg). ``arcs``: each leg's heading turns at a steady rate from
    the last leg's to its own (a circular arc, sampled every ``ARC_DT`` s or finer) instead of
    a straight chord with a corner at each end: the paths then hold turns as a helix does.
    With both off the draws are those of the corners alone (the same paths). ``stops``: the
    settle and the hover legs hold their point still (``FlightPath.stops``; the same draws);
    without it, a hover leg between moving legs swings its point out and back, and so does the
    settle before the first leg (``bench/hover_legs.py`` measures by how much)."""
    lo, hi = leg_seconds
    out = []
    for _ in range(n):
        p0 = np.asarray(start, dtype=np.float64)
        t, p = ([0.0, settle], [p0, p0]) if settle > 0 else ([0.0], [p0])
        yaw = rng.uniform(-np.pi, np.pi)
        while t[-1] < seconds:
            held = hover > 0.0 and rng.uniform() < hover
            leg = rng.uniform(lo, hi)
            last, yaw = yaw, yaw + rng.uniform(-turn, turn)
            v = rng.uniform(*speed)
            rate = rng.uniform(-climb, climb)
            if held:
                yaw, v, rate = last, 0.0, 0.0
            if arcs and not held:
                s = np.linspace(0.0, leg, max(1, int(np.ceil(leg / ARC_DT))) + 1)[1:]
                for ds, step in zip(np.diff(np.r_[0.0, s]), _arc(last, yaw, v, rate, leg, s),
                                    strict=True):
                    t.append(t[-1] + ds)
                    p.append(p[-1] + step)
                continue
            step = np.array([v * np.cos(yaw), v * np.sin(yaw), rate]) * leg
            t.append(t[-1] + leg)
            p.append(p[-1] + step)
        out.append(FlightPath(np.array(t), np.array(p), "random path", stops=stops))
    return out


ARC_DT = 0.5  # [s] an arc leg's points at most this far apart (the pilot preset's turns of
# <= 90 degrees over legs of >= 2 s: <= 0.4 rad between points)


def _arc(yaw0: float, yaw1: float, v: float, climb: float, leg: float,
         s: np.ndarray) -> np.ndarray:
    """The steps (len(s), 3) [m] between successive points at times ``s`` (increasing, the
    last ``leg``) of a leg that turns at a steady rate from heading ``yaw0`` to ``yaw1`` [rad]
    at ``v`` m/s, climbing at ``climb`` m/s: the exact circular arc."""
    w = (yaw1 - yaw0) / leg
    u = np.r_[0.0, s]
    if abs(w) * leg < 1e-9:  # straight
        x, y = v * np.cos(yaw0) * u, v * np.sin(yaw0) * u
    else:
        h = yaw0 + w * u
        x, y = v / w * (np.sin(h) - np.sin(yaw0)), -v / w * (np.cos(h) - np.cos(yaw0))
    pos = np.stack([x, y, climb * u], axis=1)
    return np.diff(pos, axis=0)


def straight(start, speed: float, heading: float, seconds: float, climb: float = 0.0,
             name: str = "forward flight") -> FlightPath:
    """A straight path from ``start`` at ``speed`` [m/s] horizontally along ``heading`` [rad
    from x towards y], climbing at ``climb`` m/s, for ``seconds``: forward flight."""
    start = np.asarray(start, dtype=np.float64)
    v = np.array([speed * np.cos(heading), speed * np.sin(heading), climb])
    return FlightPath(np.array([0.0, seconds]), np.stack([start, start + v * seconds]), name)


def figure_eight(width: float = 8.0, height: float = 4.0, speed: float = 1.0,
                 seconds: float = 60.0, altitude: float = 10.0, dt: float = 0.25,
                 name: str = "figure of eight") -> FlightPath:
    """A figure of eight ``width`` x ``height`` [m] (x = w/2 sin s, y = h/2 sin 2s, centred on
    the origin at ``altitude``) flown at ``speed`` [m/s] along its length for ``seconds``,
    sampled every ``dt`` s: the issue's test path."""
    s = np.linspace(0.0, 2 * np.pi, 4001)
    x, y = width / 2 * np.sin(s), height / 2 * np.sin(2 * s)
    length = np.r_[0.0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
    t = np.arange(int(round(seconds / dt)) + 1) * dt
    u = np.interp((speed * t) % length[-1], length, s)
    points = np.stack([width / 2 * np.sin(u), height / 2 * np.sin(2 * u),
                       np.full_like(u, altitude)], axis=1)
    return FlightPath(t, points, name)


def helix(radius: float = 2.0, climb: float = 0.1, speed: float = 1.0, seconds: float = 60.0,
          altitude: float = 10.0, dt: float = 0.25, name: str = "climbing helix") -> FlightPath:
    """A helix of ``radius`` [m] about the vertical through (0, 0), from (radius, 0,
    ``altitude``), flown at ``speed`` [m/s] horizontally while climbing at ``climb`` [m/s]."""
    t = np.arange(int(round(seconds / dt)) + 1) * dt
    a = speed * t / radius
    points = np.stack([radius * np.cos(a), radius * np.sin(a), altitude + climb * t], axis=1)
    return FlightPath(t, points, name)


def write_csv(path: FlightPath, out) -> None:
    """``path`` as a CSV path file (header t,x,y,z), written atomically."""
    from tombo.io import write_text

    lines = ["t,x,y,z"] + [f"{t:.6g},{x:.6f},{y:.6f},{z:.6f}"
                           for t, (x, y, z) in zip(path.t, path.points, strict=True)]
    write_text(FilePath(out), "\n".join(lines) + "\n")
