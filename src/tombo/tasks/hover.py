"""Hold the target altitude upright: the seed's fitness (§4.2, Eq. 2).

    value = sum over control steps i of ( w1 / ((dis_i / tol)^2 + 1) + w2 * YDot_i )

with dis_i the altitude minus the target altitude and YDot_i the dot product of the body's up
axis and world up, both after control step i. ``w1 / ((dis / tol)^2 + 1)`` is dm_control's
``tolerance(..., sigmoid='long_tail')`` shape: 1 at the target, half at ``tol`` off. The seed's
Eq. 2 is ``tol`` = 1 m (the default); a smaller one (beyond the seed) rewards precision more
sharply while keeping the long tail's pull from far away.

==========  =====================================================  =============
term        per control step                                       weight
==========  =====================================================  =============
altitude    1 / ((dis_i / tol)^2 + 1)                              w1 = 225, tol = 1 m
upright     YDot_i = body up . world up                            w2 = 2
wide        1 / ((dis_i / wide_tolerance)^2 + 1), beyond the seed  w_wide = 0: none
==========  =====================================================  =============

With ``w_wide`` > 0 (beyond the seed) a second altitude term of the same shape and a wider
tolerance, w_wide / ((dis_i / wide_tolerance)^2 + 1), is added: under a tolerance much tighter
than the distances the wind carries a flight off, the sharp term gives almost nothing to a
flight 2 m low and to one on the ground alike, so that nothing in it pays for surviving a
downdraft; the wide term does (``wide_tolerance`` = 1 m is the seed's own Eq. 2 term).

With ``upright_gate`` (beyond the seed) the altitude term counts at each step only as much as
the body is upright: w1 max(0, YDot_i) / ((dis_i / tol)^2 + 1). Under Eq. 2 a controller that
tumbles through 10 m scores nearly as well as one that hovers upright (w2 = 2 against
w1 = 225), and raising w2 instead would pay a dragonfly that landed upright (the episode holds
its landing state) for the rest of the episode; the gate pays uprightness only where the
altitude is held.

``w_command_rate``, ``w_turn`` and ``turn_scale``, ``w_spin``, ``spin_scale`` and
``spin_window`` (beyond the seed; 0: none) add the natural-flight costs of ``tombo.tasks.base``
after the upright term: on the commands' rate of change (no bang-bang), on turning about the
vertical (no circling) and on the heading's steady rotation (no spinning on the spot).

A failed simulation (non-finite, MuJoCo warning) scores ``-inf``: the worst.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tombo.tasks.base import (  # noqa: F401 (public here too)
    Task,
    check_tolerance,
    flight_metrics,
    natural_terms,
)

TARGET_ALTITUDE = 10.0  # seed §4.1: target altitude 10 m
W1 = 225.0  # seed §4.2: w1 = 225
W2 = 2.0  # seed §4.2: w2 = 2
TOLERANCE = 1.0  # seed §4.2: Eq. 2's 1 / (dis^2 + 1), half at 1 m off
W_WIDE = 0.0  # beyond the seed: the wide altitude term's weight; 0: none (the seed's Eq. 2)


@dataclasses.dataclass(frozen=True)
class AltitudeTask(Task):
    """The seed's Eq. 2 terms (with the wide term and the upright gate): altitude, upright,
    and between them a subclass's ``point_terms`` (none here). Subclasses name the target."""

    target_altitude: float = TARGET_ALTITUDE
    """seed §4.1: target altitude 10 m."""
    w1: float = W1
    """seed §4.2: the altitude term's weight: w1 / ((dis / tolerance)^2 + 1) per control step,
    dis the altitude error [m]."""
    w2: float = W2
    """seed §4.2: the upright term's weight: w2 x (body up . world up) per control step."""
    tolerance: float = TOLERANCE
    """seed §4.2: [m] Eq. 2's altitude term halves 1 m off; smaller: sharper."""
    upright_gate: bool = False
    """Beyond the seed: the altitude (and point) term counts only as much as the body is
    upright, max(0, body up . world up), at each step."""
    w_wide: float = W_WIDE
    """Beyond the seed: a second altitude term w_wide / ((dis / wide_tolerance)^2 + 1), so
    that surviving a downdraft pays under a tight tolerance; 0: none."""
    wide_tolerance: float = TOLERANCE
    """[m] the wide altitude term's tolerance (w_wide)."""
    w_command_rate: float = 0.0
    """Beyond the seed (tombo.tasks.base.natural_terms): per airborne control step, a cost of
    w_command_rate x the commands' mean square change (fractions of their ranges; no
    bang-bang); each step after the touch costs the whole weight; 0: none."""
    w_turn: float = 0.0
    """Beyond the seed: a cost of w_turn x min(1, (rate of turn about world up /
    turn_scale)^2) per airborne control step (no circling; the rate at each control step, so
    the body's yaw wobble at the wing beat counts too; after the touch: w_turn); 0: none."""
    turn_scale: float = 1.0
    """[rad/s] the rate of turn that costs the whole w_turn."""
    w_spin: float = 0.0
    """Beyond the seed: a cost of w_spin x s^2 / (s^2 + 1) per airborne control step, s the
    heading's net change over the last spin_window s, per second, less the task's own (a
    path's way; 0 for a point), over spin_scale (no spinning on the spot; a wobble of amplitude
    A at the beat moves the rate by at most 2 A / spin_window; after the touch: w_spin); 0:
    none."""
    spin_scale: float = 1.0
    """[rad/s] the steady rate of turn that costs half of w_spin."""
    spin_window: float = 1.0
    """[s] the spin term's rate is the heading's net change over this long (many beats)."""

    def __post_init__(self):
        super().__post_init__()
        for name, unit in (("turn_scale", "rad/s"), ("spin_scale", "rad/s"),
                           ("spin_window", "s")):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"task {name} must be > 0 {unit}, got {getattr(self, name)!r}")
        if self.w_spin < 0.0:
            raise ValueError(f"task w_spin must be >= 0, got {self.w_spin!r}")

    def natural(self, result, asked_rate=None) -> dict[str, np.ndarray]:
        """The natural-flight terms of this task's weights (tombo.tasks.base.natural_terms)."""
        return natural_terms(result, self.w_command_rate, self.w_turn, self.turn_scale,
                             self.w_spin, self.spin_scale, self.spin_window, asked_rate)

    def terms(self, result) -> dict[str, np.ndarray]:
        """Each weighted term, summed over the episode's control steps, (P,) each."""
        g = gate(result, self.upright_gate)
        return {**altitude_terms(self, result, g), **self.point_terms(result, g),
                "upright": self.w2 * np.sum(result.up_dot, axis=1), **self.natural(result)}

    def point_terms(self, result, g) -> dict[str, np.ndarray]:
        """Terms for the target point, with the upright gate's factor ``g`` (none)."""
        return {}


@dataclasses.dataclass(frozen=True)
class HoverTask(AltitudeTask):
    name = "hover"

    @property
    def target(self) -> tuple[float, float, float]:
        """The point the flight is measured from (the start is above the origin)."""
        return (0.0, 0.0, self.target_altitude)


def altitude_terms(task, result, g) -> dict[str, np.ndarray]:
    """The altitude term, and the wide one where ``task.w_wide`` is set, (P,) each, with the
    upright gate's factor ``g``."""
    dz = result.altitude - task.target_altitude

    def term(weight: float, tolerance: float) -> np.ndarray:
        d = dz / tolerance
        return weight * np.sum(g / (d * d + 1.0), axis=1)

    terms = {"altitude": term(task.w1, task.tolerance)}
    if task.w_wide != 0.0:
        terms["altitude_wide"] = term(task.w_wide, task.wide_tolerance)
    return terms


def gate(result, on: bool):
    """The upright gate's factor per control step, max(0, YDot_i) (P, T); 1 when off."""
    return np.maximum(result.up_dot, 0.0) if on else 1.0
