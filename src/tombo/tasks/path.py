"""Path following and forward flight: hold a point that moves (beyond the seed).

    value = sum over control steps i of
            ( w1 g_i / ((dz_i / tol)^2 + 1) + w3 g_i / ((d_i / tol)^2 + 1) + w2 * YDot_i )

the station task's terms (``tombo.tasks.station``) with the point moving: dz_i is the altitude
less the path point's altitude and d_i the distance from the path's point, both at the end of
control step i (``sim.Result.target``, the moving target the flight was shown: ``tombo.paths``),
measured in tolerances as the station task's (``position_tolerance`` horizontally, ``tolerance``
vertically), and g_i the upright gate (``upright_gate``; 1 when off). A flight that lags the
point by a metre at 1 m/s keeps half the point's term; one that leaves the path but keeps its
altitude keeps the altitude term, the survival pull of the seed's Eq. 2.

==========  =====================================================  ==================
term        per control step                                       weight
==========  =====================================================  ==================
altitude    g_i / ((dz_i / tol)^2 + 1)                             w1 = 225 (seed's)
position    g_i / ((dh_i / tol_h)^2 + (dz_i / tol)^2 + 1)           w3 = 225 (station's)
upright     YDot_i                                                 w2 = 2 (seed's)
velocity    g_i / ((|v_i - u_i| / v_scale)^2 + 1), airborne steps    w_velocity = 0
==========  =====================================================  ==================

The velocity term (beyond the seed; off at weight 0) pays for moving as the path moves: v_i is
the flyer's mean velocity and u_i the path point's over the last ``velocity_window`` seconds
before step i's end (position differences, 3D, so the wing beat's wobble averages out), counted
from the first step a whole window after the start; it halves ``velocity_scale`` m/s off
(``hold_velocity_scale`` m/s where the point holds still, if set: a hover leg). The
point's term alone pays nothing to a flyer that has fallen a few tolerances behind a moving
point, whatever it does; this term pays it for flying the path's velocity from anywhere, so a
search that starts from a hover has a slope towards moving at all.

The paths a training flies are the task's to draw (``paths``): the ``path`` task draws random
waypoint sequences (``tombo.paths.random_paths``: legs of random length, speed in
``path_speed``, turns up to +-``path_turn`` at corners or along arcs (``path_arcs``), climbs up
to +-``path_climb``, a share ``path_hover`` of the legs holding their point), the ``forward``
task straight paths at ``forward_speed`` along ``forward_heading`` (degrees from world x towards
y), climbing at ``forward_climb``: forward flight at a commanded speed and heading. A turn is a
path. Every path starts at the flight's start point. Its controllers want the path observations
(``tombo.observations``: the way to the point and the path's velocity in the heading frame).

Natural motion: the upright gate pays the point only while upright; terms for smooth commands
(a cost on command rate or effort) belong to the hover task's terms (``AltitudeTask``), which
this task inherits and extends with its point's term.
"""

from __future__ import annotations

import dataclasses
import types

import numpy as np

from tombo import paths
from tombo.tasks.base import step_length, window_rate, window_steps
from tombo.tasks.hover import AltitudeTask, altitude_terms, gate
from tombo.tasks.station import W3

STILL = 1e-3  # [m/s] a path point slower than this over a window holds still (a hover leg)


@dataclasses.dataclass(frozen=True)
class PathTask(AltitudeTask):
    """The hover task's fields, the point's (``w3``, ``position_tolerance``) and the random
    paths' (``path_speed``, ``path_climb``, ``path_legs``, ``path_turn``)."""

    name = "path"
    w3: float = W3
    """station, path: the weight of the distance-to-the-point term (as w1)."""
    position_tolerance: float = 1.0
    """station, path: the point's term halves this far off horizontally [m] (vertically:
    tolerance)."""
    path_speed: tuple[float, float] = (0.0, 1.0)
    """path: each random path leg's speed [m/s], uniform in [low, high]
    (tombo.paths.random_paths)."""
    path_climb: float = 0.3
    """path: each leg's climb rate [m/s], uniform in +- this."""
    path_legs: tuple[float, float] = (2.0, 5.0)
    """path: each leg's length [s], uniform in [low, high]."""
    path_turn: float = 180.0
    """path: each leg turns from the last by up to +- this [deg] (the first heading uniform)."""
    path_hover: float = 0.0
    """path: the chance that a leg holds its point (a hover leg; 0: none)."""
    path_arcs: bool = False
    """path: each leg turns steadily from the last leg's heading to its own (an arc); false:
    straight legs with a corner between."""
    path_stops: bool = False
    """path: the random paths' settle and hover legs hold their point still, the path
    stopping at each (``tombo.paths.FlightPath.stops``); false: the point swings out and back
    through them."""
    w_velocity: float = 0.0
    """path: the weight of the velocity term (the path's velocity matched; 0: off)."""
    velocity_scale: float = 0.5
    """path: the velocity term halves this far from the path's velocity [m/s]."""
    velocity_window: float = 0.25
    """path: the velocity term's velocities are means over this long [s] (several beats)."""
    hold_velocity_scale: float = 0.0
    """path: the velocity term's scale [m/s] where the path's point holds still (with
    path_stops: the hover legs, the settle), so that a hover nearer rest pays more; 0:
    velocity_scale there too."""

    def __post_init__(self):
        super().__post_init__()  # (every field finite)
        for name in ("path_speed", "path_legs"):
            value = np.atleast_1d(np.asarray(getattr(self, name), dtype=np.float64))
            if not (value.shape == (2,) and 0.0 <= value[0] <= value[1] and
                    (value[1] > 0 or name == "path_speed")):
                raise ValueError(f"task {name} must be [low, high] with 0 <= low <= high "
                                 f"(and high > 0 for path_legs), got {getattr(self, name)}")
            object.__setattr__(self, name, (float(value[0]), float(value[1])))
        if not 0.0 <= self.path_hover <= 1.0:
            raise ValueError(f"task path_hover must be in [0, 1], got {self.path_hover}")
        for name in ("path_climb", "path_turn", "w_velocity", "hold_velocity_scale"):
            if getattr(self, name) < 0:
                raise ValueError(f"task {name} must be >= 0, got {getattr(self, name)}")
        for name in ("velocity_scale", "velocity_window"):
            if not getattr(self, name) > 0:
                raise ValueError(f"task {name} must be > 0, got {getattr(self, name)}")

    @property
    def target(self) -> tuple[float, float, float]:
        """Where a path starts by default (the start is above the origin)."""
        return (0.0, 0.0, self.target_altitude)

    @property
    def top_speed(self) -> float:
        """The fastest path speed [m/s] the task trains on."""
        return self.path_speed[1]

    def paths(self, rng: np.random.Generator, starts: np.ndarray,
              seconds: float) -> list[paths.FlightPath]:
        """One random path per start point (n, 3), ``seconds`` long."""
        return [paths.random_paths(rng, 1, seconds, s, speed=self.path_speed,
                                   climb=self.path_climb, leg_seconds=self.path_legs,
                                   turn=np.radians(self.path_turn), hover=self.path_hover,
                                   arcs=bool(self.path_arcs),
                                   stops=bool(self.path_stops))[0] for s in starts]

    def points(self, result) -> np.ndarray:
        """The point at each step's end (P, T, 3): the path's (``sim.Result.target``); for a
        flight shown a fixed target instead, ``target`` (station keeping at the start)."""
        if result.target is not None:
            return result.target
        return np.broadcast_to(np.array(self.target), (*result.altitude.shape, 3))

    def point_terms(self, result, g) -> dict[str, np.ndarray]:
        """The moving point's term (module docstring)."""
        target = self.points(result)
        dz = (result.altitude - target[..., 2]) / self.tolerance
        dh2 = ((result.horizontal - target[..., :2]) ** 2).sum(axis=2)
        d2 = dh2 / self.position_tolerance**2 + dz * dz
        terms = {"position": self.w3 * np.sum(g / (d2 + 1.0), axis=1)}
        if self.w_velocity > 0.0:
            terms["velocity"] = self.w_velocity * self.velocity_term(result, target, g)
        return terms

    def velocity_steps(self, time: np.ndarray) -> int:
        """The velocity window in control steps of a record's step end times ``time``."""
        return max(1, int(round(self.velocity_window / step_length(time))))

    def velocity_term(self, result, target, g) -> np.ndarray:
        """sum_i g_i / ((|v_i - u_i| / velocity_scale)^2 + 1) over the airborne steps a whole
        window after the start (module docstring), (P,): a landed flyer's held state earns
        nothing, even where the path stands still."""
        t = result.time
        w = self.velocity_steps(t)
        if len(t) <= w:
            return np.zeros(len(result.altitude))
        pos = np.concatenate([result.horizontal, result.altitude[..., None]], axis=2)
        span = (t[w:] - t[:-w])[None, :, None]
        way = target[:, w:] - target[:, :-w]
        e2 = ((((pos[:, w:] - pos[:, :-w]) - way) / span) ** 2).sum(axis=2)
        e2 = e2 / self.scales2(way, span[..., 0])
        airborne = t[None, w:] <= result.airtime[:, None] + 1e-9
        gw = np.broadcast_to(g, result.altitude.shape)[:, w:]
        return np.sum(np.where(airborne, gw / (e2 + 1.0), 0.0), axis=1)

    def scales2(self, way: np.ndarray, span: np.ndarray):
        """The velocity term's squared scale for the point's moves ``way`` (..., 3) over
        windows of ``span`` s (...): ``hold_velocity_scale`` where the point moved under
        1 mm/s (it holds still, as ``asked_rate`` reads a hover leg), ``velocity_scale``
        elsewhere (a float when hold_velocity_scale is off)."""
        if not self.hold_velocity_scale > 0.0:
            return self.velocity_scale**2
        holds = np.sqrt((way**2).sum(axis=-1)) <= STILL * span
        return np.where(holds, self.hold_velocity_scale**2, self.velocity_scale**2)

    def terms(self, result) -> dict[str, np.ndarray]:
        """Altitude (from the path's altitude), position and upright, (P,) each."""
        g = gate(result, self.upright_gate)
        # the hover task's altitude terms, measured from the path's altitude at each step
        moving = types.SimpleNamespace(target_altitude=self.points(result)[..., 2], **{
            k: getattr(self, k) for k in ("w1", "tolerance", "w_wide", "wide_tolerance")})
        return {**altitude_terms(moving, result, g), **self.point_terms(result, g),
                "upright": self.w2 * np.sum(result.up_dot, axis=1),
                **self.natural(result, self.asked_rate(result) if self.w_spin else None)}

    def asked_rate(self, result) -> np.ndarray:
        """(P, T) the heading rate the path asks for (the spin term's u_i): the net change per
        second, over the spin window, of the heading of the point's way (its displacement over
        the last spin window); where the point holds (moves under 1 mm/s over the window) its
        way is the last one it had (a hover leg asks for no turn), before its first move the
        first one; NaN (no cost) for the first two windows, 0 for a point that never moves."""
        target = self.points(result)
        t = result.time
        dt = step_length(t)
        w = window_steps(self.spin_window, dt)
        way = np.zeros(target.shape[:2] + (2,))
        way[:, w:] = target[:, w:, :2] - target[:, :-w, :2]
        moves = np.hypot(way[..., 0], way[..., 1]) > STILL * w * dt
        steps = np.arange(len(t))
        last = np.maximum.accumulate(np.where(moves, steps, -1), axis=1)
        first = np.argmax(moves, axis=1)
        last = np.where(last < 0, first[:, None], last)
        rows = np.arange(len(target))[:, None]
        heading = np.arctan2(way[rows, last, 1], way[rows, last, 0])
        rate = window_rate(t, np.unwrap(heading, axis=1), self.spin_window)
        rate[:, :2 * w] = np.nan  # the way's heading needs a window, its rate another
        return np.where(moves.any(axis=1)[:, None], rate, 0.0)

    def metrics(self, result) -> dict[str, np.ndarray]:
        """Airtime, uprightness and the distance from the path's point (``path_metrics``)."""
        return {**super().metrics(result), **path_metrics(result, self.points(result))}


@dataclasses.dataclass(frozen=True)
class ForwardTask(PathTask):
    """Forward flight at ``forward_speed`` [m/s] along ``forward_heading`` [deg], climbing at
    ``forward_climb`` [m/s]: the path task on straight paths."""

    name = "forward"
    forward_speed: float = 1.0
    """forward: the commanded horizontal speed [m/s]."""
    forward_heading: float = 0.0
    """forward: the commanded heading [deg from world x towards y]."""
    forward_climb: float = 0.0
    """forward: the commanded climb rate [m/s]."""

    def __post_init__(self):
        super().__post_init__()
        if self.forward_speed < 0:
            raise ValueError(f"task forward_speed must be >= 0, got {self.forward_speed}")

    @property
    def top_speed(self) -> float:
        return float(np.hypot(self.forward_speed, self.forward_climb))

    def paths(self, rng, starts, seconds):
        """One straight path per start point (the rng is not drawn from)."""
        return [paths.straight(s, self.forward_speed, np.radians(self.forward_heading), seconds,
                               self.forward_climb) for s in starts]


def path_metrics(result, target=None) -> dict[str, np.ndarray]:
    """``path_rmse_m`` and ``path_max_m``: the distance from the path's point at the same time
    (``target`` (P, T, 3), default ``sim.Result.target``), RMS and max over the airborne control
    steps (NaN with none)."""
    target = result.target if target is None else target
    airborne = (result.time[None, :] <= result.airtime[:, None] + 1e-9) & \
        np.isfinite(result.altitude)
    position = np.concatenate([result.horizontal, result.altitude[..., None]], axis=2)
    d = np.where(airborne, np.linalg.norm(position - target, axis=2), np.nan)
    with np.errstate(all="ignore"):
        rms = np.sqrt(np.nanmean(d * d, axis=1))
        peak = np.nanmax(np.where(np.isnan(d), -np.inf, d), axis=1)
    return {"path_rmse_m": rms, "path_max_m": np.where(np.isfinite(peak), peak, np.nan)}
