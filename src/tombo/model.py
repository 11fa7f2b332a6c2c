"""The seed's dragonfly as a MuJoCo model, built from its MJCF files with parameters (MjSpec).

    model = build_model(ModelConfig(scale=0.1))      # a real-size dragonfly
    model = build_model(air=AirConfig(mode="random"))

The MJCF files (``models/dragonfly/``) are the seed's 10x-size model (seed §3.1); this module
scales it, sets the density and the wing size, writes the air settings into the ``tombo.air``
instance, scales the contact time constant with sqrt(scale) (at least 2 time steps), and
retunes the wing servos so that every hinge keeps the bandwidth ``servo_omega`` whatever its
inertia: the servo stiffness is ``omega^2 / invweight0`` (``tombo.wings`` computes it from the
compiled model) and the damping ``2 zeta omega / invweight0`` (set here, as the joint damping
that MuJoCo's Euler integrator applies implicitly). ``models/dragonfly/README.md`` maps every
parameter onto the XML.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from tombo.air import PLUGIN, WINGS_PLUGIN, AirConfig

MODEL_DIR = Path(__file__).parent / "models" / "dragonfly"
SCENE_XML = MODEL_DIR / "scene.xml"
WINGS = ("fore_left", "fore_right", "hind_left", "hind_right")
ROOT_BODY = "thorax"


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Parameters of the dragonfly model. Lengths are at ``scale`` 1 (the seed's 10x model)."""

    scale: float = 1.0  # seed §3.1: 10x a real dragonfly; 0.1 = real size
    density: float = 120.0  # seed §3.1: 120 kg/m^3
    wing_span: float = 0.067  # hinge to tip [m]: with the 1.6 cm thorax, 15 cm wingspan (§3.1)
    wing_chord: float = 0.020  # [m], the seed leaves it open (a dragonfly's aspect ratio ~3.5)
    wing_thickness: float = 0.002  # [m], the seed leaves it open (thin, yet not a sheet)
    start_altitude: float = 10.0  # seed §4.1: start at 10 m
    timestep: float = 0.0005  # [s]: the largest step that passes the convergence study (README)
    servo_omega: float = 1500.0  # servo bandwidth [rad/s]: ~6x the 40 Hz stroke's 251 rad/s
    servo_zeta: float = 1.0  # servo damping ratio: critical; stable to omega*dt < 4 zeta
    air: AirConfig = dataclasses.field(default_factory=AirConfig)

    def __post_init__(self):
        for name in ("scale", "density", "wing_span", "wing_chord", "wing_thickness",
                     "timestep", "servo_omega", "servo_zeta"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"model {name} must be a positive number, got {value!r}")


def _spec(config: ModelConfig) -> mujoco.MjSpec:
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
    root.pos = np.array([0.0, 0.0, config.start_altitude])
    spec.key("start").qpos = _start_qpos(spec, config.start_altitude)

    plugins = {p.name: p for p in spec.plugins}
    plugins["air"].config = config.air.config()
    wings = plugins["wings"]
    wings.config = {**wings.config, "omega": repr(float(config.servo_omega))}
    assert plugins["air"].plugin_name == PLUGIN and wings.plugin_name == WINGS_PLUGIN
    return spec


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


def build_spec(config: ModelConfig | None = None, **overrides) -> mujoco.MjSpec:
    """The dragonfly scene's MjSpec with parameters applied and servos tuned."""
    config = dataclasses.replace(config or ModelConfig(), **overrides)
    spec = _spec(config)
    model = spec.compile()
    omega, zeta = config.servo_omega, config.servo_zeta
    for wing in WINGS:
        for hinge in ("flap", "twist"):
            joint = model.joint(f"{wing}_{hinge}")
            inertia = 1.0 / model.dof_invweight0[joint.dofadr[0]]
            spec.joint(f"{wing}_{hinge}").damping = [2.0 * zeta * omega * inertia, 0.0, 0.0]
    # every actuator a zero-gain command input of tombo.wings (as in dragonfly.xml): MuJoCo's
    # actuation stage is switched off, as they exert no force anyway and tombo.wings reads ctrl
    # itself (the stage costs ~4 % of a step); a force-producing actuator keeps it on
    if command_only(model):
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    # no sensors: the sensor stage (which still asks every plugin) is skipped; a model with
    # sensors keeps it
    if not model.nsensor:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    return spec


def build_model(config: ModelConfig | None = None, **overrides) -> mujoco.MjModel:
    """Compile the dragonfly scene; keyword overrides replace fields of ``config``."""
    return build_spec(config, **overrides).compile()


def command_only(model: mujoco.MjModel) -> bool:
    """Whether every actuator is a zero-gain, zero-bias command input without dynamics."""
    return bool(model.nu) and not model.na and not model.actuator_plugin.max() >= 0 and \
        not np.any(model.actuator_gainprm) and not np.any(model.actuator_biasprm)


def build_model_and_xml(config: ModelConfig | None = None,
                        **overrides) -> tuple[mujoco.MjModel, str]:
    """The compiled model and its MJCF (what a trajectory file keeps to redraw the flight)."""
    spec = build_spec(config, **overrides)
    return spec.compile(), spec.to_xml()


def weight(model: mujoco.MjModel) -> float:
    """The dragonfly's weight [N]."""
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROOT_BODY)
    return float(model.body_subtreemass[root] * -model.opt.gravity[2])
