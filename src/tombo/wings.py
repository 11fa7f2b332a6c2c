"""Wing commands: per wing a frequency f [Hz], an amplitude A [rad] and a twist tau [rad].

The ``tombo.wings`` plugin turns them into strokes at every physics step (see its source,
``air/csrc/wings.c``): a phase phi advancing by 2 pi f dt, a flap target A sin(phi) (positive =
wing up) and a twist target tau h(phi), h a smooth step that is 1 on the upstroke and 0 on the
downstroke, so tau is the upstroke's feathering angle ("rowing": flat down, feathered up).

Command ranges (the command actuators' ``ctrlrange`` in ``dragonfly.xml``; the seed gives none):

=========  ===============  ===============================================================
command    range            why
=========  ===============  ===============================================================
frequency  0 .. 40 Hz       a rowing stroke at 40 Hz, +-1.2 rad lifts 2.8x the weight with
                            the body held (drag only); Sympetrum beats at 41.5 Hz (Azuma 1985)
amplitude  0 .. 1.2 rad     +-69 deg: wide enough to hover on drag alone (REFERENCE.md)
twist      -1.5 .. 1.5 rad  up to ~86 deg of feathering, either way
=========  ===============  ===============================================================

The config keys ``model.frequency_range``, ``amplitude_range`` and ``twist_range`` set other
ranges (the ctrlrange then); ``model.twist_law = "held"`` makes tau the twist angle itself,
held through the stroke (tombo.wings' ``twist``).

Commands are arrays ``(P, 4, 3)``: individuals x wings (``WINGS`` order) x (f, A, tau).

The real dragonfly (``models/anax``, ``ModelConfig(flyer="anax")``) takes the plugin's
``dragonfly`` commands instead, six per wing (``DRAGONFLY_COMMANDS``): frequency [Hz],
amplitude [rad], stroke offset [rad], angle of attack on the downstroke and on the upstroke
[rad], each held through its half-stroke with a smooth rotation between, and a phase lead
[rad] (the fore/hind phase is the hind wings' lead over the fore wings'); arrays
``(P, 4, 6)``. Their ranges (``models/anax/anax.xml``, from the published kinematics):

===========  ================  ===========================================================
command      range             source
===========  ================  ===========================================================
frequency    0 .. 40 Hz        Anax parthenope julius beats at 26.5-29 Hz (Azuma & Watanabe
                               1988); 40 leaves room above, as the seed's range
amplitude    0 .. 0.9 rad      +-52 deg; flap first harmonics 40/45 deg (Wang & Russell
                               2007), +-43/+-47 deg (Azuma et al. 1985)
offset       -0.5 .. 0.5 rad   +-29 deg; mean flap angles -3/+2 deg (Azuma et al. 1985),
                               with room to trim and roll
attack_down  0 .. 1.4 rad      up to 80 deg; 52 deg at mid-downstroke (Sun & Lan 2004)
attack_up    0 .. 1.4 rad      up to 80 deg; 8 deg at mid-upstroke (Sun & Lan 2004)
phase        -3.14 .. 3.14     any lead; the hindwing leads by 180 deg (Sun & Lan 2004,
                               hover), ~22 deg (Wang & Russell 2007), 77 deg (Azuma 1985)
===========  ================  ===========================================================
"""

from __future__ import annotations

import mujoco
import numpy as np

from tombo.model import WINGS

COMMANDS = ("frequency", "amplitude", "twist")
DRAGONFLY_COMMANDS = ("frequency", "amplitude", "offset", "attack_down", "attack_up", "phase")
EXTRA_STATE = 3  # the plugin state's last numbers: positive work, net work, touch latch


def commands(model: mujoco.MjModel) -> tuple[str, ...]:
    """The model's commands per wing: ``DRAGONFLY_COMMANDS`` where it has their actuators
    (``tombo.wings`` with ``commands = dragonfly`` requires them), else the seed's
    ``COMMANDS``."""
    name = f"{WINGS[0]}_{DRAGONFLY_COMMANDS[3]}"
    dragonfly = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) >= 0
    return DRAGONFLY_COMMANDS if dragonfly else COMMANDS


def state_slots(model: mujoco.MjModel) -> np.ndarray:
    """``plugin_state`` indices of the wings instance's positive work [J], net work [J] and
    touch latch (1 once a physics step found a contact; the caller clears it)."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, "wings")
    if i < 0:
        raise ValueError("the model has no plugin instance named 'wings' (tombo.wings)")
    end = model.plugin_stateadr[i] + model.plugin_statenum[i]
    return np.arange(end - EXTRA_STATE, end)


def actuator_ids(model: mujoco.MjModel) -> np.ndarray:
    """Actuator ids (4, K) of the command inputs, in ``WINGS`` x ``commands(model)`` order."""
    return np.array([[model.actuator(f"{w}_{c}").id for c in commands(model)] for w in WINGS])


def command_ranges(model: mujoco.MjModel) -> np.ndarray:
    """Command ranges (4, K, 2): low and high of each wing's commands."""
    return model.actuator_ctrlrange[actuator_ids(model)]


def flap_dofs(model: mujoco.MjModel) -> np.ndarray:
    """qvel indices of the four flap hinges, in ``WINGS`` order."""
    return np.array([model.joint(f"{w}_flap").dofadr[0] for w in WINGS])


def flap_direction(qvel: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """The seed's flap-direction inputs: +1 while a wing rises, -1 while it falls, (P, 4)."""
    return np.where(qvel[:, dofs] >= 0.0, 1.0, -1.0)


def constant(model: mujoco.MjModel, *command: float):
    """A controller that ignores its observations and sends one command to every wing: the
    seed's (f, A, tau), or the dragonfly's six (``commands(model)``); ValueError for a command
    outside the model's range (rather than a silent clip) or the wrong number of them."""
    names = commands(model)
    if len(command) != len(names):
        raise ValueError(f"the model takes {len(names)} commands per wing "
                         f"({', '.join(names)}), got {len(command)}")
    command = np.array(command, dtype=float)
    ranges = command_ranges(model)[0]
    for name, value, (lo, hi) in zip(names, command, ranges, strict=True):
        if not lo <= value <= hi:
            raise ValueError(f"{name} {value:g} is outside the command range {lo:g} .. {hi:g}")
    command = np.broadcast_to(command, (4, len(names)))

    def controller(obs: np.ndarray) -> np.ndarray:
        return np.broadcast_to(command, (obs.shape[0], *command.shape))

    return controller
