"""The seed's controller (§3.2): a three-layer feed-forward network, 9 inputs, 24 hidden.

    net = MLP.from_genomes(genomes, NetworkSpec(outputs=12), command_ranges(model))
    commands = net(obs)                  # (P, 9) -> (P, 4, 3), one set of weights per row

One set of weights per individual; each layer is one batched matrix product for the whole
population. The seed names the layers but not the activations or scalings; tombo's choices:

- inputs: the nine observations of ``tombo.observations`` (``observations = "seed"``; the
  extended sets ``velocity`` (16), ``airspeed`` (16) and ``station`` (18) go beyond the seed,
  optionally through a low-pass filter, ``velocity_filter``), with the altitude
  multiplied by ``altitude_scale`` = 0.1 /m (the 10 m target becomes 1; the seed's other inputs
  are in [-1, 1]);
- hidden: tanh, with biases (``hidden_activation``; "logistic": the outputs' sigmoid);
- steering (beyond the seed, ``steer_gain`` > 0, sets with the way back to a point): the
  horizontal velocity inputs read the velocity minus a commanded one, ``steer_gain`` x the way
  back capped at ``steer_speed``: an outer position loop around a network that learnt to hold
  its velocity at zero, so that a hover controller (``init``, ``transfer``) keeps station;
- outputs: a logistic sigmoid (``output_activation``; "clipped": linear units of the sigmoid's
  slope at zero, clipped to [0, 1]), with biases, mapped linearly onto each command's range, so
  every output is a valid command and a zero network commands the middle of every range; or, with a
  ``trim`` (frequency, amplitude, twist) given (beyond the seed), the sigmoid is shifted so that
  a zero network commands the trim on every wing (and the range stays the whole range).

12 outputs give each wing (fore_left, fore_right, hind_left, hind_right) its own (frequency,
amplitude, twist), in that order; 6 outputs give the fore pair and the hind pair one triple
each (left = right, seed §3.2).

18 outputs (beyond the seed) drive a flyer with dragonfly commands (``tombo.wings``
``DRAGONFLY_COMMANDS``, the anax flyer): output 0 is the wing-beat frequency of all four
wings (a dragonfly beats its wings at one frequency, so the fore/hind phase holds); outputs
1-16 give each wing, in ``WINGS`` order, its amplitude, stroke offset, angle of attack on the
downstroke and on the upstroke; output 17 is the hind wings' phase lead over the fore wings
(whose phase command is 0, or the nearest value in range). Each is mapped linearly onto the
command's range (``wings.command_ranges``, documented in ``tombo.wings``: 0-40 Hz, 0-0.9 rad,
+-0.5 rad, 0-1.4 rad twice, +-pi). The seed's ``trim`` does not apply to them.

Genome layout (a flat float64 vector of ``NetworkSpec.size`` genes, row-major):
``[W1 (I x 24), b1 (24), W2 (24 x K), b2 (K)]``, with ``hidden = tanh(x @ W1 + b1)`` (or the
sigmoid, ``hidden_activation``) and ``y = sigmoid(hidden @ W2 + b2)`` (or clipped linear,
``output_activation``); with the seed's I = 9
inputs, K = 12 gives 540 genes, K = 6 gives 390.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from tombo import observations as obs_sets

HIDDEN = 24  # seed §3.2: 24 hidden units
OUTPUTS = (12, 6, 18)  # seed §3.2: 12 (per wing) or 6 (per wing pair); 18: dragonfly commands
DRAGONFLY_OUTPUTS = 18
ALTITUDE_SCALE = 0.1  # 1/m: the seed's 10 m target altitude becomes 1


@dataclasses.dataclass(frozen=True)
class NetworkSpec:
    """The controller's network (a config's ``[network]``): its shape, its inputs and how its
    outputs map to wing commands."""

    hidden: int = HIDDEN
    """seed §3.2: 24 hidden units."""
    outputs: int = 12
    """seed §3.2: 12 (per wing) or 6 (per wing pair); 18: dragonfly commands (model.flyer
    anax)."""
    altitude_scale: float = ALTITUDE_SCALE
    """[1/m] the altitude input's scale: the seed's 10 m target altitude becomes 1; 0 (beyond the
    seed): the network does not see its altitude, only its error from the target's (sets with
    it), so that it flies a path at any altitude as at the one it learnt (transfer folds a
    network's altitude input into its biases at its target's altitude; scripts/blind_pilot.py
    so makes a trained pilot blind)."""
    observations: str = "seed"
    """seed §3.2: the nine inputs; the other sets (velocities, the way to a point, a path's
    velocity now and ahead) are beyond the seed (tombo.observations)."""
    trim: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Beyond the seed: the command (frequency Hz, amplitude rad, twist rad) a zero network
    sends every wing; [0, 0, 0]: none, the middle of each range (the seed's mapping)."""
    velocity_filter: float = 0.0
    """Beyond the seed: time constant [s] of a low-pass filter on the velocity inputs of the
    extended sets (every wing stroke shakes the body); 0: none."""
    offset_filter: float = 0.0
    """Beyond the seed: time constant [s] of a low-pass filter on the offset from the point (sets
    with the way back): three more inputs, the offset and the altitude error so filtered, a
    leaky integral over it (tombo.observations); 0: none."""
    steer_gain: float = 0.0
    """Beyond the seed: steering towards the point (sets with the way back): the velocity
    inputs read the velocity less steer_gain [1/s] x the way back, capped at steer_speed, so
    that a network that holds its velocity at zero flies to the point; 0: none."""
    steer_speed: float = 1.0
    """[m/s] the cap of the steering's velocity (steer_gain)."""
    dragonfly_trim: tuple[float, float, float, float, float, float] = (0.0,) * 6
    """Beyond the seed: the dragonfly commands (frequency Hz, amplitude rad, offset rad, attack
    on the down- and upstroke rad, the hind wings' phase lead rad) a zero 18-output network
    sends (issue 18's dragonfly preset); all 0: none, the middle of each range."""
    hind_trim: tuple[float, float, float, float] = (0.0,) * 4
    """Beyond the seed: the hind wings' amplitude, offset and attacks on the down- and upstroke
    [rad] a zero 18-output network sends instead of dragonfly_trim's (the trims of
    bench/forward_trim.py set the fore and hind pairs apart); all 0: dragonfly_trim's."""
    fast_trim: tuple[float, float, float, float, float, float] = (0.0,) * 6
    """Beyond the seed: a trim stroke for fast flight (as dragonfly_trim, its hind wings'
    four from fast_hind_trim where set): a zero network then sends each command at the place
    between dragonfly_trim's (forward airspeed 0 and below) and fast_trim's (fast_speed and
    above) that its forward airspeed gives, linearly (a trim scheduled by airspeed; input 11 as
    filtered: the ground speed in the sets without airspeed); all 0: none, dragonfly_trim's at
    every speed."""
    fast_hind_trim: tuple[float, float, float, float] = (0.0,) * 4
    """Beyond the seed: the hind wings' four of fast_trim (as hind_trim); all 0: fast_trim's."""
    fast_speed: float = 3.0
    """[m/s] the forward airspeed at and above which a zero network sends fast_trim's stroke."""

    hidden_activation: str = "tanh"
    """The seed names no activation: "tanh" (in [-1, 1], zero at zero); "logistic": the
    sigmoid in [0, 1], every unit as the outputs (the classic three-layer network's reading;
    issue 18's parity study varies it)."""
    output_activation: str = "logistic"
    """The seed names no activation: "logistic", the sigmoid, a smooth squashing onto each
    command's range; "clipped": linear output units (the sigmoid's slope at zero, 1/4) clipped
    to the range, as a servo clamps a linear command (issue 18's parity study varies it)."""

    CHOICES: ClassVar[dict[str, tuple]] = {"outputs": OUTPUTS,
                                           "observations": tuple(obs_sets.SETS),
                                           "hidden_activation": ("tanh", "logistic"),
                                           "output_activation": ("logistic", "clipped")}

    def __post_init__(self):
        object.__setattr__(self, "trim", tuple(float(x) for x in self.trim))
        object.__setattr__(self, "dragonfly_trim", tuple(float(x) for x in self.dragonfly_trim))
        if len(self.dragonfly_trim) != 6 or not all(np.isfinite(self.dragonfly_trim)):
            raise ValueError("network dragonfly_trim must be 6 finite numbers (frequency Hz, "
                             "amplitude, offset, attack down, attack up, phase lead rad), got "
                             f"{self.dragonfly_trim}")
        for name, size, what in (
                ("hind_trim", 4, "the hind wings' amplitude, offset, attack down, attack up rad"),
                ("fast_trim", 6, "as dragonfly_trim"), ("fast_hind_trim", 4, "as hind_trim")):
            value = tuple(float(x) for x in getattr(self, name))
            object.__setattr__(self, name, value)
            if len(value) != size or not all(np.isfinite(value)):
                raise ValueError(f"network {name} must be {size} finite numbers ({what}), got "
                                 f"{value}")
        for hind, stroke in (("hind_trim", "dragonfly_trim"), ("fast_hind_trim", "fast_trim")):
            if any(getattr(self, hind)) and not any(getattr(self, stroke)):
                raise ValueError(f"network {hind} sets the hind wings apart from {stroke}'s "
                                 f"stroke; set network.{stroke} too")
        if not (np.isfinite(self.fast_speed) and self.fast_speed > 0.0):
            raise ValueError(f"network fast_speed must be > 0 m/s, got {self.fast_speed}")
        if any(self.fast_trim):
            if not any(self.dragonfly_trim):
                raise ValueError("network fast_trim is the fast end of a schedule that starts "
                                 "at dragonfly_trim; set network.dragonfly_trim too")
            if self.observations == "seed":
                raise ValueError("network fast_trim is scheduled by the forward airspeed, which "
                                 "the seed's observations lack; use an observation set with "
                                 "velocities (airspeed, airspeed_path, ...)")
        if any(self.dragonfly_trim) and self.outputs != DRAGONFLY_OUTPUTS:
            raise ValueError("network dragonfly_trim sets the dragonfly commands of 18 outputs; "
                             f"with {self.outputs} outputs leave it all 0 (or use trim)")
        if len(self.trim) != 3 or not all(np.isfinite(self.trim)):
            raise ValueError(f"network trim must be 3 finite numbers (frequency Hz, amplitude "
                             f"rad, twist rad), got {self.trim}")
        if self.outputs not in OUTPUTS:
            raise ValueError(f"network outputs must be 12 or 6 (seed §3.2), or 18 (dragonfly "
                             f"commands), got {self.outputs}")
        if self.outputs == DRAGONFLY_OUTPUTS and any(self.trim):
            raise ValueError("network trim sets the seed's (frequency, amplitude, twist); with "
                             "18 outputs (dragonfly commands) leave it [0, 0, 0]")
        if self.observations not in obs_sets.SETS:
            raise ValueError(f"network observations must be one of {', '.join(obs_sets.SETS)}, "
                             f"got {self.observations!r}")
        if self.hidden < 1:
            raise ValueError(f"network hidden must be >= 1, got {self.hidden}")
        if self.hidden_activation not in self.CHOICES["hidden_activation"]:
            raise ValueError("network hidden_activation must be 'tanh' or 'logistic', got "
                             f"{self.hidden_activation!r}")
        if self.output_activation not in self.CHOICES["output_activation"]:
            raise ValueError("network output_activation must be 'logistic' or 'clipped', got "
                             f"{self.output_activation!r}")
        if not (np.isfinite(self.velocity_filter) and self.velocity_filter >= 0.0):
            raise ValueError(f"network velocity_filter must be >= 0 s, got {self.velocity_filter}")
        if not (np.isfinite(self.altitude_scale) and self.altitude_scale >= 0.0):
            raise ValueError(f"network altitude_scale must be >= 0 /m, got {self.altitude_scale}")
        if not (np.isfinite(self.offset_filter) and self.offset_filter >= 0.0):
            raise ValueError(f"network offset_filter must be >= 0 s, got {self.offset_filter}")
        if self.offset_filter > 0.0 and self.observations not in obs_sets.OFFSET_SETS:
            raise ValueError(f"network offset_filter filters the way to the point, which "
                             f"observations {self.observations!r} lacks; use one of "
                             f"{', '.join(repr(x) for x in obs_sets.OFFSET_SETS)}, or "
                             "offset_filter 0")
        for name in ("steer_gain", "steer_speed"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"network {name} must be >= 0, got {value}")
        if self.steer_gain > 0.0 and self.observations not in STEERABLE:
            raise ValueError(f"network steer_gain steers by the way back to the point, which "
                             f"observations {self.observations!r} lacks; use "
                             f"{' or '.join(repr(s) for s in STEERABLE)}, or steer_gain 0")
        if self.velocity_filter > 0.0 and self.observations == "seed":
            raise ValueError("network velocity_filter filters the velocity inputs, which the "
                             "seed's nine observations lack; use observations 'velocity', "
                             "'airspeed', 'station' or 'airspeed_station', or velocity_filter 0")

    @property
    def inputs(self) -> int:
        """Network inputs: the size of the observation set (with an offset filter's three)."""
        return obs_sets.size(self.observations, self.offset_filter > 0.0)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Each input's name (``tombo.observations.names``), in order."""
        return obs_sets.names(self.observations, self.offset_filter > 0.0)

    @property
    def size(self) -> int:
        """Genes in a genome."""
        return self.inputs * self.hidden + self.hidden + self.hidden * self.outputs + self.outputs

    def unpack(self, genomes: np.ndarray) -> tuple[np.ndarray, ...]:
        """Genomes (P, size) -> W1 (P, I, H), b1 (P, H), W2 (P, H, K), b2 (P, K), as views."""
        genomes = np.asarray(genomes, dtype=np.float64)
        if genomes.ndim != 2 or genomes.shape[1] != self.size:
            raise ValueError(f"genomes must be (P, {self.size}) for {self.inputs}-{self.hidden}-"
                             f"{self.outputs}, got {genomes.shape}")
        i, h, k = self.inputs, self.hidden, self.outputs
        cuts = np.cumsum([i * h, h, h * k])
        w1, b1, w2, b2 = np.split(genomes, cuts, axis=1)
        p = len(genomes)
        return w1.reshape(p, i, h), b1, w2.reshape(p, h, k), b2


# the sets with the way back (inputs 16, 17); the path sets also show the path's velocity
STEERABLE = ("airspeed_station", "station", *obs_sets.PATH_SETS)


# what must match for a genome to mean the same network under another spec (transfer; the
# steering may differ: a hover network steered to a point is the point of it)
SAME = ("hidden", "outputs", "altitude_scale", "trim", "velocity_filter", "dragonfly_trim",
        "hind_trim", "fast_trim", "fast_hind_trim", "fast_speed", "hidden_activation",
        "output_activation")
FAST = ("fast_trim", "fast_hind_trim", "fast_speed")  # a schedule transfer may add (transfer)


def transfer(genome: np.ndarray, source: NetworkSpec, target: NetworkSpec,
             altitude: float | None = None) -> np.ndarray:
    """A genome of ``source`` as a genome of ``target`` that commands the same: each input's
    weights go to the input of the same name (``tombo.observations.names``), the inputs that
    only ``target`` reads get zero weights. ValueError if the two differ in anything else
    (``SAME``) or ``source`` reads an input that ``target`` lacks.

    A ``target`` with ``altitude_scale`` 0 does not see its altitude: the altitude input's
    weights times its value at ``altitude`` [m] (the one ``source`` learnt to hold, its
    task's target; required then) go into the hidden biases, so that the two command the
    same at that altitude, and the new network everywhere as the old one there.

    A ``target`` may add a fast trim (``fast_trim``, scheduled by the forward airspeed) to a
    ``source`` without one: the two then command the same at forward airspeed 0 and below,
    and beyond it the schedule moves the new one's stroke towards fast_trim's (a start for a
    training that flies faster, not the same controller)."""
    fold = source.altitude_scale > 0.0 and target.altitude_scale == 0.0
    if fold and (altitude is None or not np.isfinite(altitude)):
        raise ValueError("moving a network onto altitude_scale 0 needs the altitude it learnt "
                         "to hold")
    adds_fast = not any(source.fast_trim)
    for name in SAME:
        a, b = getattr(source, name), getattr(target, name)
        if name == "altitude_scale" and fold:
            continue
        if name in FAST and adds_fast:
            continue
        if a != b:
            raise ValueError(f"its network {name} is {a}, this config's {b}; set network.{name} "
                             f"to {list(a) if isinstance(a, tuple) else a!r}")
    a, b = source.offset_filter, target.offset_filter
    if a > 0.0 and a != b:  # (none to one adds the filtered inputs, at zero weight)
        raise ValueError(f"its network offset_filter is {a}, this config's {b}; set "
                         f"network.offset_filter to {a}")
    old, new = source.input_names, target.input_names
    lacking = [n for n in old if n not in new]
    if lacking:
        raise ValueError(f"it reads {', '.join(lacking)}, which observations "
                         f"{target.observations!r} lacks; use a set with every input of "
                         f"{source.observations!r}")
    w1, b1, w2, b2 = source.unpack(np.asarray(genome, dtype=np.float64)[None])
    moved = np.zeros((target.inputs, target.hidden))
    moved[[new.index(n) for n in old]] = w1[0]
    bias = b1[0]
    if fold:  # input 4, the altitude, held at its value there
        bias = bias + w1[0, 4] * (source.altitude_scale * altitude)
        moved[4] = 0.0
    return np.concatenate([moved.ravel(), bias, w2[0].ravel(), b2[0]])


@dataclasses.dataclass
class MLP:
    """A population of networks, callable on the population's observations."""

    spec: NetworkSpec
    w1: np.ndarray  # (P, 9, H)
    b1: np.ndarray  # (P, H)
    w2: np.ndarray  # (P, H, K)
    b2: np.ndarray  # (P, K)
    ranges: np.ndarray  # (4, 3, 2) command ranges

    WEIGHTS: ClassVar[tuple[str, ...]] = ("w1", "b1", "w2", "b2")  # one row per network

    def take(self, rows) -> MLP:
        """The networks ``rows`` (a slice or indices) of the population."""
        return dataclasses.replace(self, **{n: getattr(self, n)[rows] for n in self.WEIGHTS})

    def repeat(self, k: int) -> MLP:
        """Each network ``k`` times in a row: network i at rows i k .. i k + k - 1."""
        return dataclasses.replace(self, **{n: np.repeat(getattr(self, n), k, axis=0)
                                            for n in self.WEIGHTS})

    @classmethod
    def from_genomes(cls, genomes: np.ndarray, spec: NetworkSpec, ranges: np.ndarray) -> MLP:
        ranges = np.asarray(ranges, dtype=np.float64)
        commands = 6 if spec.outputs == DRAGONFLY_OUTPUTS else 3
        if ranges.shape != (4, commands, 2):
            raise ValueError(f"a network of {spec.outputs} outputs drives {commands} commands "
                             f"per wing, but the model takes {ranges.shape[1]} (ranges "
                             f"{ranges.shape}); use outputs "
                             f"{'18' if ranges.shape[1] == 6 else '12 or 6'} for this flyer")
        return cls(spec, *spec.unpack(genomes), ranges)

    @classmethod
    def random(cls, population: int, rng: np.random.Generator, ranges: np.ndarray,
               outputs: int = 12, scale: float = 1.0) -> MLP:
        """Networks with N(0, scale) weights: the seed's population before learning."""
        spec = NetworkSpec(outputs=outputs)
        return cls.from_genomes(rng.normal(0.0, scale, (population, spec.size)), spec, ranges)

    @property
    def population(self) -> int:
        return self.w1.shape[0]

    @property
    def observations(self) -> str:
        """The observation set this network reads (``tombo.sim`` asks for it)."""
        return self.spec.observations

    @property
    def velocity_filter(self) -> float:
        """Time constant [s] of the velocity inputs' filter (``tombo.sim`` applies it)."""
        return self.spec.velocity_filter

    @property
    def offset_filter(self) -> float:
        """Time constant [s] of the filtered offset inputs (``tombo.sim`` applies it)."""
        return self.spec.offset_filter

    def trim_offset(self) -> np.ndarray:
        """(K,) what the trim adds before the output activation: where it maps the trim's place
        in each range from (the logit; clipped: 4 (place - 1/2)), zeros without a trim; a trim
        at a range's end is taken 1 % inside it."""
        if any(self.spec.dragonfly_trim):
            return self.dragonfly_trim_offset()
        if not any(self.spec.trim):
            return np.zeros(self.spec.outputs)
        lo, hi = self.ranges[..., 0], self.ranges[..., 1]  # (4, 3)
        frac = places(self.spec.trim, lo, hi)
        if self.spec.outputs == 6:
            frac = frac[[0, 2]]
        return self.inverse(frac).ravel()

    def inverse(self, frac: np.ndarray) -> np.ndarray:
        """The output activation's inverse: the sum that gives each place ``frac`` in (0, 1)."""
        if self.spec.output_activation == "clipped":
            return 4.0 * (frac - 0.5)
        return np.log(frac / (1.0 - frac))

    def dragonfly_trim_offset(self) -> np.ndarray:
        """(18,) ``inverse`` of the dragonfly trim's place in each output's range (output 0 the
        frequency, 1-16 each wing's amplitude, offset, attacks, 17 the hind wings' lead; the
        hind wings' four from ``hind_trim`` where it is set; a trim at or beyond a range's end
        is taken 1 % inside it)."""
        return self.inverse(self.trim_places(self.spec.dragonfly_trim, self.spec.hind_trim))

    def trim_places(self, trim, hind) -> np.ndarray:
        """(18,) a dragonfly trim stroke's place in each output's range (``hind``: its hind
        wings' four, all 0 for ``trim``'s), each within 1 % and 99 %."""
        lo, hi = self.ranges[0, :, 0], self.ranges[0, :, 1]  # (6,): every wing's are the same
        frac = places(trim, lo, hi)
        back = places(hind, lo[1:5], hi[1:5]) if any(hind) else frac[1:5]
        return np.concatenate([frac[:1], frac[1:5], frac[1:5], back, back, frac[5:]])

    def scheduled_trim_offset(self, forward: np.ndarray) -> np.ndarray:
        """(P, 18) what the trim adds at each forward airspeed ``forward`` (P,) [m/s]: the
        place s = clip(forward / fast_speed, 0, 1) of the way from dragonfly_trim's stroke to
        fast_trim's, each command linear in s (``NetworkSpec.fast_trim``)."""
        slow = self.trim_places(self.spec.dragonfly_trim, self.spec.hind_trim)
        fast = self.trim_places(self.spec.fast_trim, self.spec.fast_hind_trim)
        s = np.clip(np.asarray(forward, dtype=np.float64) / self.spec.fast_speed, 0.0, 1.0)
        return self.inverse(slow + s[:, None] * (fast - slow))

    def steer(self, x: np.ndarray) -> None:
        """In place: the horizontal velocity inputs (11, 12) less the commanded velocity
        towards the point, steer_gain x the way back (16, 17), capped at steer_speed; on the
        path sets also less the path's own velocity (18, 19; and the climb rate, 10, less the
        path's, 20): the path's motion fed forward, the way back as the correction."""
        way = x[:, 16:18]
        gain, cap = self.spec.steer_gain, self.spec.steer_speed
        norm = np.hypot(way[:, 0], way[:, 1])
        scale = np.minimum(gain, cap / np.where(norm > 0.0, norm, 1.0))
        x[:, 11:13] -= scale[:, None] * way
        if self.spec.observations in obs_sets.PATH_SETS:
            x[:, 11:13] -= x[:, 18:20]
            x[:, 10] -= x[:, 20]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.array(obs, dtype=np.float64)
        forward = x[:, 11].copy() if any(self.spec.fast_trim) else None  # (before steering)
        x[:, 4] *= self.spec.altitude_scale
        if self.spec.steer_gain > 0.0:
            self.steer(x)
        a = np.matmul(x[:, None, :], self.w1)[:, 0] + self.b1
        h = np.tanh(a) if self.spec.hidden_activation == "tanh" else 0.5 + 0.5 * np.tanh(0.5 * a)
        # the logistic sigmoid, written through tanh so that no exp overflows
        z = np.matmul(h[:, None, :], self.w2)[:, 0] + self.b2
        if forward is not None:
            z = z + self.scheduled_trim_offset(forward)
        elif any(self.spec.trim) or any(self.spec.dragonfly_trim):
            z = z + self.trim_offset()
        if self.spec.output_activation == "clipped":
            y = np.clip(0.5 + 0.25 * z, 0.0, 1.0)
        else:
            y = 0.5 + 0.5 * np.tanh(0.5 * z)
        if self.spec.outputs == DRAGONFLY_OUTPUTS:
            return self.dragonfly(y)
        y = y.reshape(len(y), -1, 3)
        if y.shape[1] == 2:  # fore pair, hind pair: left = right
            y = y[:, [0, 0, 1, 1]]
        lo, hi = self.ranges[..., 0], self.ranges[..., 1]
        return lo + y * (hi - lo)

    def dragonfly(self, y: np.ndarray) -> np.ndarray:
        """Outputs in (0, 1) (P, 18) -> dragonfly commands (P, 4, 6) (class docstring)."""
        return dragonfly_commands(y, self.ranges)


def places(values, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Each of ``values``' place in its range [lo, hi], within 1 % and 99 % (a trim at or
    beyond a range's end is taken 1 % inside it)."""
    return np.clip((np.array(values) - lo) / (hi - lo), 0.01, 0.99)


def dragonfly_commands(y: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """18 places in [0, 1] (P, 18) -> dragonfly commands (P, 4, 6) in ``ranges`` (4, 6, 2):
    0 the frequency of all four wings, 1-16 each wing's amplitude, offset, attack on the down-
    and upstroke (fore left, fore right, hind left, hind right), 17 the hind wings' phase
    lead; the fore wings lead by 0 (clipped into their range)."""
    lo, hi = ranges[..., 0], ranges[..., 1]  # (4, 6)
    frac = np.zeros((len(y), 4, 6))  # (the fore wings' phase: set below, not from frac)
    frac[:, :, 0] = y[:, :1]
    frac[:, :, 1:5] = y[:, 1:17].reshape(len(y), 4, 4)
    frac[:, 2:, 5] = y[:, 17:18]
    commands = lo + frac * (hi - lo)
    commands[:, :2, 5] = np.clip(0.0, lo[:2, 5], hi[:2, 5])  # the fore wings: no lead
    return commands
