"""The task base: what every task shares, written once (as dm_control's ``composer.Task``).

A task is a frozen dataclass of its weights and tolerances that says only what differs: its
``target`` point and its ``terms(result) -> {name: (P,) array}``, each weighted term summed over
the episode's control steps. The base gives the rest:

- ``fitness(result)``: the sum of the terms, in their order; a failed simulation (non-finite,
  MuJoCo warning) or a non-finite sum scores ``-inf``, the worst;
- ``metrics(result)``: airtime, altitude error, uprightness and drift from the target
  (``flight_metrics``);
- the checks of its fields on construction: every field finite, every ``*tolerance`` field a
  positive number of metres.

Natural flight (beyond the seed; ``natural_terms``, for any task to add): costs over the airborne
control steps (those that end before the touch) on what makes a flight look unlike a
dragonfly's, each off at weight 0:

============  ===========================================================  ===============
term          per airborne control step                                   weight
============  ===========================================================  ===============
command_rate  - mean over the commands of (c_i - c_{i-1})^2, c each          w_command_rate
              command as the fraction of its range (0 .. 1, as sent)
turn          - min(1, (r_i / turn_scale)^2), r_i the rate of turn about   w_turn
              world up [rad/s]
spin          - s_i^2 / (s_i^2 + 1), s_i = (h_i - u_i) / spin_scale, h_i   w_spin
              the heading's net change over the last spin_window s per
              second, u_i the same of what the task asks (a path's way;
              0 for a fixed point), from the step after a whole window
============  ===========================================================  ===============

A bang-bang controller, whose commands jump between the ends of their ranges, pays up to
``w_command_rate`` per step; a smooth one next to nothing. A flight that circles (turns
steadily about the vertical) pays ``w_turn`` per step at turn_scale rad/s and beyond. The
turn term reads the rate at each control step, so the body's yaw wobble at the wing beat
counts as much as a steady turn; the spin term reads the heading's net change over a window of
many beats (``sim.Result.heading``, unwrapped), so that a wobble of amplitude A moves its rate
by at most 2 A / spin_window (by nothing where the window holds whole beats) and what is left
is the steady rotation: a hover that spins on the spot pays half of ``w_spin`` per step at
spin_scale rad/s, and the cost rises smoothly towards the whole weight without a flat cap (a
cap at a small rate made the turn term flat above it: docs/dragonfly.md). The costs count
only while airborne, so that they never outweigh the altitude term a flight gives
up by landing: keep each weight below the altitude term's (the seed's w1 = 225 per step).
"""

from __future__ import annotations

import abc
import dataclasses
import warnings
from typing import ClassVar

import numpy as np


class Task(abc.ABC):
    """A flight task (module docstring). Subclasses are frozen dataclasses."""

    name: ClassVar[str]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if f.name.endswith("tolerance"):
                check_tolerance(getattr(self, f.name), f.name)
            elif not np.all(np.isfinite(getattr(self, f.name))):  # (a number or a range)
                raise ValueError(f"task {f.name} must be a finite number")

    @property
    @abc.abstractmethod
    def target(self) -> tuple[float, float, float]:
        """The point the flight is measured from (x, y, altitude)."""

    @abc.abstractmethod
    def terms(self, result) -> dict[str, np.ndarray]:
        """Each weighted term, summed over the episode's control steps, (P,) each."""

    def fitness(self, result) -> np.ndarray:
        """The sum of the terms, (P,); failed individuals ``-inf``."""
        value = sum(self.terms(result).values())
        return np.where(result.failed | ~np.isfinite(value), -np.inf, value)

    def metrics(self, result) -> dict[str, np.ndarray]:
        """Per-individual figures for reports: airtime, altitude error, uprightness, drift."""
        x, y, altitude = self.target
        return flight_metrics(result, altitude, (x, y))


def natural_terms(result, w_command_rate: float = 0.0, w_turn: float = 0.0,
                  turn_scale: float = 1.0, w_spin: float = 0.0, spin_scale: float = 1.0,
                  spin_window: float = 1.0,
                  asked_rate: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The natural-flight costs (module docstring), (P,) each, those of non-zero weight;
    ``asked_rate`` (P, T): the heading rate the task asks for (``u_i``; None: 0)."""
    terms: dict[str, np.ndarray] = {}
    airborne = result.time[None, :] <= result.airtime[:, None] + 1e-9  # (P, T)
    if w_command_rate != 0.0:
        c = result.commands.reshape(*result.commands.shape[:2], -1)  # (P, T, 4K)
        step = np.zeros(c.shape[:2])
        step[:, 1:] = np.mean(np.diff(c, axis=1) ** 2, axis=2)
        terms["command_rate"] = -w_command_rate * np.sum(np.where(airborne, step, 1.0), axis=1)
    if w_turn != 0.0:
        turn = np.minimum((result.yaw_rate / turn_scale) ** 2, 1.0)
        terms["turn"] = -w_turn * np.sum(np.where(airborne, turn, 1.0), axis=1)
    if w_spin != 0.0:
        rate = window_rate(result.time, np.unwrap(result.heading, axis=1), spin_window)
        if asked_rate is not None:
            rate = rate - asked_rate
        s2 = (rate / spin_scale) ** 2
        spin = np.where(np.isnan(rate), 0.0, s2 / (s2 + 1.0))  # (no whole window yet: 0)
        terms["spin"] = -w_spin * np.sum(np.where(airborne, spin, 1.0), axis=1)
    return terms


def step_length(time: np.ndarray) -> float:
    """The control step [s] of a record's step end times (the median step; the one time
    itself for a record of one step)."""
    t = np.asarray(time, dtype=np.float64)
    return float(np.median(np.diff(t))) if len(t) > 1 else float(t[0])


def window_steps(window: float, dt: float) -> int:
    """The whole number of control steps of ``dt`` nearest ``window`` seconds (at least one;
    a half step rounds up, whether ``dt`` is the nominal step or a median of step times that
    differs from it in the last digits)."""
    return max(1, int(np.floor(window / dt + 0.5 + 1e-9)))


def window_rate(time: np.ndarray, angle: np.ndarray, window: float) -> np.ndarray:
    """(P, T) the net change per second of ``angle`` (P, T; unwrapped) over the last
    ``window`` seconds before each step's end (``window_steps`` control steps); NaN up to and
    including the step a whole window after the start (the angle before the first step is
    not recorded)."""
    t = np.asarray(time, dtype=np.float64)
    w = window_steps(window, step_length(t))
    rate = np.full(angle.shape, np.nan)
    if len(t) > w:
        rate[:, w:] = (angle[:, w:] - angle[:, :-w]) / (t[w:] - t[:-w])
    return rate


def check_tolerance(tolerance: float, name: str = "tolerance") -> None:
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"task {name} must be a positive number of metres, got {tolerance!r}")


def flight_metrics(result, target_altitude: float,
                   target_xy=(0.0, 0.0)) -> dict[str, np.ndarray]:
    """Airtime, RMS and max altitude error, mean uprightness and the horizontal drift from
    ``target_xy`` (RMS and max) over the airborne part."""
    airborne = result.time[None, :] <= result.airtime[:, None] + 1e-9
    airborne &= np.isfinite(result.altitude)
    err = np.where(airborne, result.altitude - target_altitude, np.nan)
    up = np.where(airborne, result.up_dot, np.nan)
    drift = np.full(err.shape, np.nan)
    if result.horizontal is not None:
        d = np.linalg.norm(result.horizontal - np.asarray(target_xy, dtype=float), axis=2)
        drift = np.where(airborne, d, np.nan)
    with warnings.catch_warnings():  # an individual with no airborne step gives NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return {
            "airtime_s": result.airtime.copy(),
            "altitude_rmse_m": np.sqrt(np.nanmean(err * err, axis=1)),
            "altitude_max_error_m": np.nanmax(np.abs(err), axis=1),
            "mean_up_dot": np.nanmean(up, axis=1),
            "drift_rms_m": np.sqrt(np.nanmean(drift * drift, axis=1)),
            "drift_max_m": np.nanmax(drift, axis=1),
        }
