"""The seed's dragonfly as a MuJoCo model, built from its MJCF files with parameters (MjSpec).

    model = build_model(ModelConfig(scale=0.1))      # a real-size dragonfly
    model = build_model(air=AirConfig(mode="random"))

The MJCF files (``models/dragonfly/``) are the seed's 10x-size model (seed §3.1); this module
scales it, sets the density and the wing size, writes the air settings into the ``tombo.air``
instance, scales the contact time constant with sqrt(scale) (at least 2 time steps), and
retunes the wing servos so that every hinge keeps the bandwidth ``servo_omega`` whatever its
inertia: the servo stiffness is ``omega^2 / invweight0`` (``tombo.wings`` computes it from the
compiled model) and the damping ``2 zeta omega / invweight0`` (set here, as the joint damping
that MuJoCo's Euler integrator applies implicitly). ``models/dragonfly/README.md`` (the model
card) maps every parameter onto the XML.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import mujoco
import numpy as np

from tombo.air import PLUGIN, WINGS_PLUGIN, AirConfig

MODEL_DIR = Path(__file__).parent / "models" / "dragonfly"
SCENE_XML = MODEL_DIR / "scene.xml"
# the flyers: the seed's 10x dragonfly, and Anax parthenope julius at its real size
SCENES = {"seed": SCENE_XML, "anax": MODEL_DIR.parent / "anax" / "scene.xml"}
FLYERS = tuple(SCENES)
INTEGRATORS = ("Euler", "implicit", "implicitfast")  # RK4: tombo.wings refuses it
MUSCLE = ("auto", "on", "off")
WING_LAWS = ("auto", "off", "dickinson1999", "wang2004")
TWIST_LAWS = ("rowing", "held")  # tombo.wings' `twist` (the seed's commands)
COMMAND_RANGE_KEYS = {"frequency_range": "frequency", "amplitude_range": "amplitude",
                      "twist_range": "twist"}  # config key -> the seed flyer's command
# the stroke-plane inclination each flyer's MJCF is written with [deg from the body's long axis]
STROKE_PLANE = {"seed": 90.0, "anax": 52.0}
# the seed geometry's fields, which the anax flyer (explicit sizes and masses) does not take
SEED_GEOMETRY = ("scale", "density", "wing_span", "wing_chord", "wing_thickness")
WINGS = ("fore_left", "fore_right", "hind_left", "hind_right")
ROOT_BODY = "thorax"


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Parameters of the dragonfly model. Lengths are at ``scale`` 1 (the seed's 10x model)."""

    scale: float = 1.0
    """seed §3.1: 10x a real dragonfly; 0.1 = real size."""
    density: float = 120.0
    """seed §3.1: 120 kg/m^3."""
    wing_span: float = 0.067
    """Hinge to tip [m]: with the 1.6 cm thorax, a 15 cm wingspan (seed §3.1)."""
    wing_chord: float = 0.020
    """[m], the seed leaves it open (a dragonfly's aspect ratio ~3.5)."""
    wing_thickness: float = 0.002
    """[m], the seed leaves it open (thin, yet not a sheet)."""
    start_altitude: float = 10.0
    """seed §4.1: start at 10 m."""
    timestep: float = 0.0005
    """[s]: the convergence study (docs/dragonfly-model-studies.md)."""
    servo_omega: float = 1500.0
    """Servo bandwidth [rad/s]: ~6x the 40 Hz stroke's 251 rad/s."""
    servo_zeta: float = 1.0
    """Servo damping ratio: critical; stable to omega*dt < 4 zeta."""
    flyer: str = "seed"
    """Beyond the seed: which flyer (SCENES): "seed", the seed's 10x dragonfly; "anax", Anax
    parthenope julius at its real size (models/anax/README.md), with dragonfly commands."""
    stroke_plane: float = -1.0
    """The stroke plane's inclination to the body's long axis [deg]; < 0: the flyer's own
    (STROKE_PLANE: the seed's 90, the flap axis along the body; anax 52, Sun & Lan 2004)."""
    muscle: str = "auto"
    """The muscle budget (tombo.wings' torque_limit, power_limit): "auto" = on for anax, off
    for the seed's flyer. Both caps are on beat means (muscle_limits)."""
    muscle_power: float = 156.0
    """Maximum mechanical power of dragonfly flight muscle [W per kg of muscle] (Wakeling &
    Ellington 1997, J. Exp. Biol. 200:583, Sympetrum sanguineum)."""
    muscle_fraction: float = 0.6
    """Flight muscle's share of the body mass (up to 60 %: Marden 1989, Physiol. Zool. 62:505,
    Plathemis lydia)."""
    muscle_force: float = 57.0
    """Maximum force of a flight motor [N per kg of it] (Marden & Allen 2002, PNAS 99:4161, as
    cited by Schilder & Marden 2004, J. Exp. Biol. 207:767), acting at the wing's radius of
    the second moment of area (ibid.)."""
    muscle_reserve: float = 0.5
    """The muscle budget's reserve [beats at the commanded frequency] (tombo.wings'
    ``muscle_reserve``): both caps hold for beat means, with this much to spend above them
    within a beat; 0: every step's torque and power capped (a stricter reading of the
    sources); 0 to 100."""
    integrator: str = "Euler"
    """MuJoCo's integrator (RK4 is refused: tombo.wings' oscillators do not advance in its
    stages)."""
    wing_law: str = "auto"
    """The lift law on the four wing boxes (tombo.air's `wings` keys): "auto" = dickinson1999
    for anax, off for the seed's flyer (its presets unchanged); air.wings, if set, decides."""
    twist_law: str = "rowing"
    """How the seed's flyer turns its twist command tau into the twist hinge's target
    (tombo.wings' ``twist``; the seed says only that the output is "the rotation angle of the
    wing about the X axis"): "rowing", tau h(phi), the upstroke's feathering angle (flat down,
    feathered up: a stroke that rows); "held", tau itself, held whatever the stroke (the
    controller times any feathering)."""
    frequency_range: tuple[float, float] = (0.0, 0.0)
    """The seed flyer's flap frequency command range [Hz] (the actuators' ctrlrange, onto which
    the network's outputs map); [0, 0]: the MJCF's, 0 to 40 Hz (tombo.wings' docs say why)."""
    amplitude_range: tuple[float, float] = (0.0, 0.0)
    """The seed flyer's flap amplitude command range [rad]; [0, 0]: the MJCF's, 0 to 1.2."""
    twist_range: tuple[float, float] = (0.0, 0.0)
    """The seed flyer's twist command range [rad]; [0, 0]: the MJCF's, -1.5 to 1.5."""
    visuals: bool = True
    """The dragonfly's looks (tombo.visuals) in what is drawn: the MJCF that trajectories carry
    (videos, .glb, pages) and `tombo viewer` show drawn-only geoms over the boxes (no mass, air
    or contact: the physics is bit-identical); false: the bare boxes. The simulation itself
    never carries them."""
    air: AirConfig = dataclasses.field(default_factory=AirConfig)
    """The air model (a config's own section, ``[air]``)."""

    CHOICES: ClassVar[dict[str, tuple]] = {"flyer": FLYERS, "muscle": MUSCLE,
                                           "wing_law": WING_LAWS, "integrator": INTEGRATORS,
                                           "twist_law": TWIST_LAWS}

    def __post_init__(self):
        for name in ("scale", "density", "wing_span", "wing_chord", "wing_thickness",
                     "timestep", "servo_omega", "servo_zeta", "muscle_power",
                     "muscle_fraction", "muscle_force"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"model {name} must be a positive number, got {value!r}")
        if self.integrator == "RK4":
            raise ValueError("model integrator RK4 is not supported: tombo.wings' oscillators "
                             "do not advance in its stages (the wings would stand still); use "
                             + ", ".join(INTEGRATORS))
        for name, allowed in self.CHOICES.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"model {name} must be one of {', '.join(allowed)}, got "
                                 f"{getattr(self, name)!r}")
        if not isinstance(self.visuals, bool | np.bool_):
            raise ValueError(f"model visuals must be true or false, got {self.visuals!r}")
        if not np.isfinite(self.stroke_plane) or self.stroke_plane > 180.0:
            raise ValueError(f"model stroke_plane must be 0-180 degrees (< 0: the flyer's own), "
                             f"got {self.stroke_plane!r}")
        if not 0.0 <= self.muscle_reserve <= 100.0:
            raise ValueError(f"model muscle_reserve must be 0 to 100 beats, got "
                             f"{self.muscle_reserve!r}")
        if self.muscle_fraction > 1.0:
            raise ValueError(f"model muscle_fraction is a share of the body mass (0-1], got "
                             f"{self.muscle_fraction!r}")
        for name in COMMAND_RANGE_KEYS:
            object.__setattr__(self, name, self._command_range(name))
        if self.flyer != "seed":
            seed = ModelConfig()
            for name in (*COMMAND_RANGE_KEYS, "twist_law"):
                if getattr(self, name) != getattr(seed, name):
                    raise ValueError(f"model {name} is the seed's flyer's; flyer {self.flyer!r} "
                                     f"takes dragonfly commands with their own ranges "
                                     f"(models/{self.flyer}/{self.flyer}.xml): leave {name} unset")
            for name in SEED_GEOMETRY:
                if getattr(self, name) != getattr(seed, name):
                    raise ValueError(f"model {name} shapes the seed's flyer; flyer "
                                     f"{self.flyer!r} has its own sizes and masses "
                                     f"(models/{self.flyer}/README.md): leave {name} unset")

    def _command_range(self, name: str) -> tuple[float, float]:
        """A command range key checked, as a tuple: [0, 0] (the MJCF's) or [low, high] within
        what the stroke can mean: a frequency below the servo bandwidth omega / 2 pi (the
        servos follow nothing faster), an amplitude up to pi, a twist within +-pi."""
        value = getattr(self, name)
        try:
            lo, hi = (float(v) for v in value)
        except (TypeError, ValueError):
            raise ValueError(f"model {name} must be two numbers [low, high] (or [0, 0]: the "
                             f"MJCF's), got {value!r}") from None
        if (lo, hi) == (0.0, 0.0):
            return lo, hi
        top = {"frequency_range": self.servo_omega / (2 * np.pi), "amplitude_range": np.pi,
               "twist_range": np.pi}[name]
        bottom = -np.pi if name == "twist_range" else 0.0
        if not (np.isfinite(lo) and np.isfinite(hi) and bottom <= lo < hi <= top):
            raise ValueError(f"model {name} must be [low, high] with {bottom:.4g} <= low < high "
                             f"<= {top:.4g} (or [0, 0]: the MJCF's), got {[lo, hi]!r}")
        return lo, hi

    @property
    def stroke_plane_deg(self) -> float:
        """The stroke-plane inclination in effect [deg]."""
        return STROKE_PLANE[self.flyer] if self.stroke_plane < 0 else float(self.stroke_plane)

    @property
    def muscle_on(self) -> bool:
        return self.muscle == "on" or (self.muscle == "auto" and self.flyer == "anax")

    @property
    def wing_law_in_effect(self) -> str:
        """The wing law the air instance gets ("off": the seed's law on every geom)."""
        if self.wing_law == "auto":
            return "dickinson1999" if self.flyer == "anax" else "off"
        return self.wing_law


def _spec(config: ModelConfig) -> mujoco.MjSpec:
    if config.flyer != "seed":
        return _flyer_spec(config)
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    spec.option.timestep = config.timestep
    s = config.scale
    root = spec.body(ROOT_BODY)
    for body in root.find_all(mujoco.mjtObj.mjOBJ_BODY):
        body.pos = np.asarray(body.pos) * s
    for joint in root.find_all(mujoco.mjtObj.mjOBJ_JOINT):
        joint.pos = np.asarray(joint.pos) * s
    for geom in root.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        geom.size = np.asarray(geom.size) * s
        geom.pos = np.asarray(geom.pos) * s
        geom.density = config.density
        geom.solref = [contact_timeconst(geom.solref[0], s, config.timestep), geom.solref[1]]
    for wing in WINGS:
        geom = spec.geom(wing)
        side = np.sign(geom.pos[1])
        geom.size = np.array([config.wing_chord, config.wing_span, config.wing_thickness]) * s / 2
        geom.pos = np.array([0.0, side * config.wing_span / 2, 0.0]) * s
    _place_and_configure(spec, root, config)
    if config.integrator != "Euler":
        spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{config.integrator.upper()}")
    return spec


def _flyer_spec(config: ModelConfig) -> mujoco.MjSpec:
    """A flyer with its own sizes and masses (models/<flyer>/): the time step, the contact
    time constant (at least 2 steps), the air, the servo bandwidth, the stroke plane."""
    spec = mujoco.MjSpec.from_file(str(SCENES[config.flyer]))
    spec.option.timestep = config.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{config.integrator.upper()}")
    root = spec.body(ROOT_BODY)
    for geom in root.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        geom.solref = [contact_timeconst(geom.solref[0], 1.0, config.timestep), geom.solref[1]]
    _place_and_configure(spec, root, config)
    return spec


def _place_and_configure(spec: mujoco.MjSpec, root, config: ModelConfig) -> None:
    """Every flyer: the start altitude (and its keyframe), the air and wing plugins' config,
    the stroke plane and the wing law."""
    root.pos = np.array([0.0, 0.0, config.start_altitude])
    spec.key("start").qpos = _start_qpos(spec, config.start_altitude)
    plugins = {p.name: p for p in spec.plugins}
    plugins["air"].config = config.air.config()
    wings = plugins["wings"]
    wings.config = {**wings.config, "omega": repr(float(config.servo_omega))}
    assert plugins["air"].plugin_name == PLUGIN and wings.plugin_name == WINGS_PLUGIN
    _stroke_plane(spec, config)
    _wing_law(spec, config)
    _commands(spec, config)


def _commands(spec: mujoco.MjSpec, config: ModelConfig) -> None:
    """The seed flyer's command ranges and twist law, where the config sets them (else the
    MJCF's: the model is left exactly as written)."""
    for name, command in COMMAND_RANGE_KEYS.items():
        rng = getattr(config, name)
        if rng != (0.0, 0.0):
            for wing in WINGS:
                spec.actuator(f"{wing}_{command}").ctrlrange = list(rng)
    if config.twist_law != "rowing":
        wings = {p.name: p for p in spec.plugins}["wings"]
        wings.config = {**wings.config, "twist": config.twist_law}


def _stroke_plane(spec: mujoco.MjSpec, config: ModelConfig) -> None:
    """Turn every wing body about the thorax's y axis from the MJCF's inclination to the
    configured one (the flap axis (sin b, 0, cos b): b = 90 deg is along the body)."""
    turn = np.radians(config.stroke_plane_deg - STROKE_PLANE[config.flyer])
    if turn == 0.0:
        return
    q = np.array([np.cos(turn / 2), 0.0, np.sin(turn / 2), 0.0])
    for wing in WINGS:
        body = spec.body(wing)
        if body.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
            body.quat = _euler_quat(spec, body)
            body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, q, np.asarray(body.quat, dtype=float))
        body.quat = out


def _euler_quat(spec: mujoco.MjSpec, body) -> np.ndarray:
    """A body's orientation given as euler angles (the MJCF's, compiled) as a quaternion."""
    model = spec.compile()
    return model.body_quat[model.body(body.name).id].copy()


def _wing_law(spec: mujoco.MjSpec, config: ModelConfig) -> None:
    """tombo.air's wing law on the four wing boxes, when on: the air section's other wing
    settings (strips, rotational lift, the pitch axis: the anax flyer's pitch hinge lies at
    the default quarter chord). Wings named in the air section (``air.wings``) take
    precedence: then the air section alone decides."""
    law = config.wing_law_in_effect
    if law == "off" or config.air.wing_names():
        return
    air = {p.name: p for p in spec.plugins}["air"]
    air.config = dataclasses.replace(config.air, wings=" ".join(WINGS),
                                     wing_coefficients=law).config()


def contact_timeconst(timeconst: float, scale: float, timestep: float) -> float:
    """The contact time constant at ``scale``: ``timeconst * sqrt(scale)``, at least 2 steps.

    Froude similarity: under gravity, times scale as the square root of lengths, so a drop
    from a height proportional to the size sinks into the floor by the same fraction of the
    size. MuJoCo cannot resolve a contact faster than 2 time steps (it would raise it there
    itself, ``refsafe``); the floor is written out so that the model shows what it simulates.
    """
    return max(float(timeconst) * float(np.sqrt(scale)), 2.0 * float(timestep))


def _start_qpos(spec: mujoco.MjSpec, altitude: float) -> np.ndarray:
    qpos = np.zeros(7 + 2 * len(WINGS))
    qpos[2], qpos[3] = altitude, 1.0
    return qpos


def build_spec(config: ModelConfig | None = None, *, looks: bool = False,
               **overrides) -> mujoco.MjSpec:
    """The dragonfly scene's MjSpec with parameters applied and servos tuned; ``looks``: with
    the drawn-only looks over the boxes where ``config.visuals`` (what is drawn, not simulated)."""
    config = dataclasses.replace(config or ModelConfig(), **overrides)
    spec = _spec(config)
    model = spec.compile()
    omega, zeta = config.servo_omega, config.servo_zeta
    for wing in WINGS:
        for hinge in ("flap", "twist"):
            joint = model.joint(f"{wing}_{hinge}")
            inertia = 1.0 / model.dof_invweight0[joint.dofadr[0]]
            spec.joint(f"{wing}_{hinge}").damping = [2.0 * zeta * omega * inertia, 0.0, 0.0]
    wings = {p.name: p for p in spec.plugins}["wings"]
    limits = muscle_limits(model, config) if config.muscle_on else (0.0, 0.0)
    if config.muscle_on or "torque_limit" in wings.config:  # (the seed's MJCF has none)
        wings.config = {**wings.config, "torque_limit": repr(limits[0]),
                        "power_limit": repr(limits[1]),
                        "muscle_reserve": repr(float(config.muscle_reserve))}
    # every actuator a zero-gain command input of tombo.wings (as in dragonfly.xml): MuJoCo's
    # actuation stage is switched off, as they exert no force anyway and tombo.wings reads ctrl
    # itself (the stage costs ~4 % of a step); a force-producing actuator keeps it on
    if command_only(model):
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    # no sensors: the sensor stage (which still asks every plugin) is skipped; a model with
    # sensors keeps it
    if not model.nsensor:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    if looks:
        add_looks(spec, config)
    return spec


def add_looks(spec: mujoco.MjSpec, config: ModelConfig) -> None:
    """The drawn-only looks over a built spec's boxes, where ``config.visuals``."""
    if config.visuals:
        from tombo.visuals import add_visuals

        add_visuals(spec, WINGS)


def build_model(config: ModelConfig | None = None, *, looks: bool = False,
                **overrides) -> mujoco.MjModel:
    """Compile the dragonfly scene (the simulated model; ``looks``: the drawn one, with the
    looks where ``config.visuals``); keyword overrides replace fields of ``config``."""
    return build_spec(config, looks=looks, **overrides).compile()


def command_only(model: mujoco.MjModel) -> bool:
    """Whether every actuator is a zero-gain, zero-bias command input without dynamics."""
    return bool(model.nu) and not model.na and not model.actuator_plugin.max() >= 0 and \
        not np.any(model.actuator_gainprm) and not np.any(model.actuator_biasprm)


def build_model_and_xml(config: ModelConfig | None = None,
                        **overrides) -> tuple[mujoco.MjModel, str]:
    """The simulated model and the MJCF that draws it (what a trajectory file keeps to redraw
    the flight): the same model with the looks where ``config.visuals``."""
    config = dataclasses.replace(config or ModelConfig(), **overrides)
    spec = build_spec(config)
    model = spec.compile()
    add_looks(spec, config)
    return model, spec.to_xml()


def muscle_limits(model: mujoco.MjModel, config: ModelConfig) -> tuple[float, float]:
    """The muscle budget per wing: (torque limit [N m] per hinge, power limit [W] per wing).

    The flight muscle, ``muscle_fraction`` of the body mass m, delivers at most
    ``muscle_power`` per kg of muscle: P = muscle_power muscle_fraction m / 4 per wing. Its
    force at the wing is at most ``muscle_force`` per kg of muscle (a flight motor's maximum
    force, Marden & Allen 2002), which acts at the radius of the second moment of the wing's
    area r2 (Schilder & Marden 2004's lever d2): T = muscle_force muscle_fraction m / 4 r2,
    r2 averaged over the four wings (a box's area between its hinge distances r0 and r1:
    r2^2 = (r1^3 - r0^3) / (3 (r1 - r0))).

    Both figures are beat means, and tombo.wings caps beat means with them (its header): the
    mean |torque| of each hinge and the mean positive power of each flap over a beat, with a
    reserve of half a beat (``muscle_reserve``), not every step's torque and power. The
    sources: Marden & Allen's 57 N/kg is a motor's maximum net force, for flyers the maximum
    load lifted (a beat mean); Schilder & Marden derive it from the basalar muscle's "mean
    force output ... under dynamic conditions (workloops)" through the lever d1/d2, d2 "where
    the mean aerodynamic force acts"; Wakeling & Ellington's 156 W/kg is a wingbeat-mean power
    (a mean-lift-coefficient analysis). docs/flyer.md#muscle-budget.
    """
    muscle = config.muscle_fraction * float(model.body_subtreemass[model.body(ROOT_BODY).id])
    r2 = []
    for wing in WINGS:
        g = model.geom(wing).id
        half = float(model.geom_size[g].max())
        frame = np.zeros(9)
        mujoco.mju_quat2Mat(frame, model.geom_quat[g])
        span = frame.reshape(3, 3)[:, int(np.argmax(model.geom_size[g]))]
        centre = abs(float(model.geom_pos[g] @ span))  # the box's centre along its span
        r0, r1 = max(centre - half, 0.0), centre + half
        r2.append(np.sqrt((r1**3 - r0**3) / (3.0 * (r1 - r0))))
    force = config.muscle_force * muscle / len(WINGS)
    return float(force * np.mean(r2)), float(config.muscle_power * muscle / len(WINGS))


def weight(model: mujoco.MjModel) -> float:
    """The dragonfly's weight [N]."""
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROOT_BODY)
    return float(model.body_subtreemass[root] * -model.opt.gravity[2])
