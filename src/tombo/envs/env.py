"""tombo's flight tasks as Gymnasium environments (one simulation each; ``vector.py``: N)."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tombo import paths, sim
from tombo.envs.flights import Flights, Setup, check_follows, observation_bounds

RENDER_SIZE = (480, 480)  # (width, height) of a frame [pixels]


def spaces_of(setup: Setup) -> tuple[spaces.Box, spaces.Box]:
    """The observation and action spaces of one flight."""
    low, high = observation_bounds(setup.observations, setup.offset_filter > 0.0)
    return (spaces.Box(low, high, dtype=np.float64),
            spaces.Box(-1.0, 1.0, (setup.outputs,), dtype=np.float64))


def as_path(path) -> paths.FlightPath | None:
    """A path to follow: a ``tombo.paths.FlightPath``, or a .csv or .json file of one (``tombo
    fly``'s; ``tombo.paths.PathError`` naming the problem), or None."""
    if path is None or isinstance(path, paths.FlightPath):
        return path
    if isinstance(path, str | os.PathLike):
        return paths.load(path)
    raise TypeError(f"path must be a tombo.paths.FlightPath or a .csv/.json file of one, got "
                    f"{type(path).__name__}")


def env_path(task: str, path, seconds: float | None) -> tuple[paths.FlightPath | None,
                                                             float | None]:
    """An environment's path (``as_path``; refused for a fixed-point task) and its episode
    length: ``seconds``, or with a path and no ``seconds`` the path's duration."""
    path = as_path(path)
    check_follows(task, path)
    return path, path.duration if path is not None and seconds is None else seconds


def step_info(step, i: int, time: float) -> dict:
    """Flight ``i``'s info after a control step: each reward term, the state it was scored on."""
    info = {f"reward_{name}": float(value[i]) for name, value in step.terms.items()}
    info.update(time=time, touched=bool(step.touched[i]), failed=bool(step.failed[i]))
    if step.distance is not None:
        info["path_distance_m"] = float(step.distance[i])
    if i in step.messages:
        info["failure"] = step.messages[i]
    return info


class FlightEnv(gym.Env):
    """A tombo flight task as a Gymnasium environment (``HoverEnv``, ``StationEnv``: the
    documented ones); see ``HoverEnv`` for the observations, actions, rewards and arguments."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, task: str = "hover", *, preset: str = "paper-12", flyer="dragonfly",
                 observations: str | None = None, wind=None, turbulence: str | None = None,
                 drag: str | None = None, seconds: float | None = None,
                 outputs: int | None = None, overrides: dict | None = None,
                 path=None, render_mode: str | None = None, width: int = RENDER_SIZE[0],
                 height: int = RENDER_SIZE[1], threads: int = 1):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        self.path, seconds = env_path(task, path, seconds)
        self.setup = Setup.resolve(task, preset=preset, flyer=flyer, observations=observations,
                                   wind=wind, turbulence=turbulence, drag=drag,
                                   seconds=seconds, outputs=outputs, overrides=overrides)
        self.flights = Flights(self.setup, 1, threads=threads,
                               track_path=render_mode is not None)
        self.observation_space, self.action_space = spaces_of(self.setup)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.setup.control_dt))}
        self.render_mode = render_mode
        self.render_size = (int(width), int(height))
        self._renderer = None
        self._stepping = np.ones(1, dtype=bool)
        self._ready = False

    @property
    def task(self):
        """The task that scores the flight (``tombo.tasks``)."""
        return self.setup.task

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode; ``options={"path": path}`` (a path task's): follow this path (a
        ``tombo.paths.FlightPath`` or a file of one) instead of the environment's."""
        super().reset(seed=seed)
        path = as_path((options or {}).get("path")) or self.path
        sim_seed = None if seed is None else int(sim.individual_seeds(seed, 1)[0])
        self.flights.reset(np.zeros(1, dtype=np.intp), [self.np_random], [sim_seed], [path])
        self._ready = True
        info = {"sim_seed": int(self.flights.seeds[0])}
        if self.flights.follows:
            info["path"] = self.flights.flown[0]
        return self.flights.obs[0].copy(), info

    def step(self, action):
        if not self._ready:
            raise RuntimeError("the episode has ended (or not begun): call reset() first")
        step = self.flights.step(np.asarray(action, dtype=np.float64)[None], self._stepping)
        terminated, truncated = bool(step.terminated[0]), bool(step.truncated[0])
        self._ready = not (terminated or truncated)
        info = step_info(step, 0, float(self.flights.k[0] * self.setup.control_dt))
        return (step.observation[0], float(step.reward[0]), terminated, truncated, info)

    def render(self):
        from tombo.envs.render import frames

        out = frames(self, [0])
        return None if out is None else out[0]

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class HoverEnv(FlightEnv):
    """
    ## Description
    Hold the target altitude upright: the seed paper's hovering task (§4.2, Eq. 2) on tombo's
    dragonfly (MuJoCo, the ``tombo.air`` drag model and ``tombo.wings`` stroke oscillators
    running inside the physics step). The flyer starts at rest at the start altitude (10 m,
    the target) with its wings still; every control step (10 ms) the agent sends each wing a
    stroke frequency, amplitude and twist, and the physics runs 20 steps of 0.5 ms.

    ## Action Space
    ``Box(-1, 1, (12,), float64)`` (``outputs=6``: ``(6,)``, one triple per wing pair, left =
    right). Each action maps linearly onto its command's range, -1 the low end and +1 the
    high end (as the seed's network's sigmoid outputs map onto them: ``tombo.wings``):

    | index | wing (12 actions)  | index (6 actions) | wing pair |
    |-------|--------------------|-------------------|-----------|
    | 0-2   | fore_left          | 0-2               | fore      |
    | 3-5   | fore_right         | 3-5               | hind      |
    | 6-8   | hind_left          |                   |           |
    | 9-11  | hind_right         |                   |           |

    each triple being (frequency, amplitude, twist):

    | command          | -1 .. +1 maps onto | (the dragonfly's command ranges, ``tombo.wings``) |
    |------------------|--------------------|---------------------------------------------------|
    | frequency        | 0 .. 40 Hz         | the stroke's frequency                            |
    | amplitude        | 0 .. 1.2 rad       | the flap's half-amplitude                         |
    | twist            | -1.5 .. 1.5 rad    | the upstroke's feathering angle                   |

    (the MJCF's ranges and twist law; ``model.frequency_range``, ``amplitude_range``,
    ``twist_range`` and ``twist_law`` set others)

    The real-size flyer (``preset="dragonfly"``, ``model.flyer = "anax"``) takes the dragonfly
    commands instead: ``Box(-1, 1, (18,))``, as its 18-output network drives it
    (``tombo.controllers.ann.dragonfly_commands``; ``setup.action_names`` names them): 0 the
    stroke frequency of all four wings, 1-16 each wing's amplitude, offset, attack on the
    down- and upstroke (fore left, fore right, hind left, hind right), 17 the hind wings'
    phase lead (the fore wings lead by 0), each onto its range in ``tombo.wings``. Action 0
    is the middle of each range, not the preset's trim stroke (``network.dragonfly_trim``,
    which its networks add before their output activation).

    ## Observation Space
    ``Box(float64)`` of the observation set ``observations`` (``tombo.observations`` has the
    definitions): ``"seed"`` (9, the default of the paper presets), ``"velocity"`` (16),
    ``"airspeed"`` (16), ``"station"`` (18), ``"airspeed_station"`` (18).

    | index  | observation                                          | range       | sets     |
    |--------|------------------------------------------------------|-------------|----------|
    | 0, 1   | sin, cos of the roll tilt                            | [-1, 1]     | all      |
    | 2, 3   | sin, cos of the pitch tilt                           | [-1, 1]     | all      |
    | 4      | thorax altitude [m] (not scaled)                     | (-inf, inf) | all      |
    | 5-8    | flap direction of each wing: +1 rising, -1 falling   | {-1, 1}     | all      |
    | 9      | altitude - target altitude [m], clipped              | [-2, 2]     | 16, 18   |
    | 10     | vertical velocity [m/s]                              | (-inf, inf) | 16, 18   |
    | 11, 12 | horizontal velocity (airspeed sets: relative to the  | (-inf, inf) | 16, 18   |
    |        | air) in the heading frame, forward, left [m/s]       |             |          |
    | 13-15  | body rates (roll, pitch, yaw) x 0.1 s [rad/s]        | (-inf, inf) | 16, 18   |
    | 16, 17 | the target point's offset, heading frame, clipped [m]| [-2, 2]     | 18       |

    With ``network.velocity_filter`` > 0 (``overrides``) inputs 10-15 are low-pass filtered as
    the trained controllers see them; with ``network.offset_filter`` > 0 three inputs follow
    the set's: the target's offset (forward, left) and the altitude error, low-pass filtered
    (``tombo.observations``), clipped to [-2, 2].

    ## Rewards
    Per control step, the task's terms (``tombo.tasks.hover``) at the state after the step,
    each also in ``info`` as ``reward_<term>``:

    - ``reward_altitude``: w1 / ((dz / tol)^2 + 1), dz the altitude error (w1 = 225,
      tol = 1 m by default: Eq. 2);
    - ``reward_upright``: w2 (body up . world up) (w2 = 2);
    - ``reward_altitude_wide`` where ``task.w_wide`` > 0; with ``task.upright_gate`` the
      altitude terms are multiplied by max(0, body up . world up);
    - the natural-flight costs where weighted (``task.w_command_rate``, ``w_turn``,
      ``w_spin``; the dragonfly preset's first two): ``reward_command_rate``,
      ``reward_turn``, ``reward_spin``, each step's share of ``tombo.tasks.base``'s costs
      (the commands' change since the last step, the rate of turn after it, the heading's
      net change over the spin window, from the step after a whole window); a touch, which
      ends the episode, adds the whole weights of the steps left to ``episode.seconds``, as
      the task charges a landed flight (landing saves no cost).

    An episode's return is the task's fitness of the same flight up to the touch (training
    holds a landed flyer and goes on scoring its landing state; an episode ends there).

    ## Starting State
    The ``start`` keyframe (at rest, 10 m up), or, with the config's ``[start]`` variation
    (``overrides``: ``start.tilt``, ``start.speed``, ...), a start drawn from the episode's
    generator as ``tombo.variation`` draws them; likewise one random steady wind and gust per
    episode with ``wind.random_*``.

    ## Episode End
    - ``terminated``: any part touched the ground (MuJoCo reports a contact after the step), or
      the simulation failed (non-finite state, a MuJoCo warning: ``info["failure"]``; that
      step's reward is 0 and the observation the last finite one).
    - ``truncated``: ``episode.seconds`` of simulated flight (the preset's: 5 s, 500 steps).

    ## Arguments
    ``gymnasium.make("tombo/Hover-v0", **kwargs)`` (``make_vec(..., num_envs=N)``: the
    native vector environment, ``tombo.envs.FlightVectorEnv``):

    - ``preset`` ("paper-12"): the ``tombo.config`` preset the settings start from
      ("paper-12", "paper-6", "robust", "station", "dragonfly": the real-size anax; its
      training variation, start and winds, is drawn per episode as ``[start]`` and
      ``wind.random_*`` say);
    - ``overrides`` (None): config keys as ``tombo train --set`` takes them, e.g.
      ``{"task.tolerance": 0.3, "start.tilt": 0.3, "model.wing_thickness": 0.0005}``;
    - ``flyer`` ("dragonfly"): a name in ``tombo.envs.FLYERS``, or a callable
      config -> (MjModel, MJCF) for another flyer with tombo's wings;
    - ``observations`` (the preset's): the observation set;
    - ``wind`` (None: the config's ``[wind]``): a ``tombo.wind.WindConfig`` (steady wind,
      turbulence, gusts); ``turbulence``: "none", "light", "moderate", "severe";
    - ``drag`` (the preset's, "uniform"): "uniform" or "random" drag points;
    - ``seconds``: episode length [s]; ``outputs``: 12 or 6 actions (18 for the anax);
    - ``render_mode`` (None or "rgb_array"), ``width``, ``height``; ``threads`` (1).

    Bad values raise ``tombo.config.ConfigError`` naming the key.

    ## Version History
    - v0: initial version.
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("task", "hover")
        super().__init__(**kwargs)


class StationEnv(FlightEnv):
    """
    ## Description
    Station keeping: hold a point in 3D upright, against the wind (``tombo.tasks.station``,
    beyond the seed). The same flyer, actions, starting state, episode end and arguments as
    ``tombo/Hover-v0`` (``HoverEnv``); the point is (``task.target_x``, ``task.target_y``,
    ``task.target_altitude``), by default (0, 0, 10) m, above the start.

    ## Action Space
    As ``HoverEnv``: ``Box(-1, 1, (12,))`` onto each wing's frequency, amplitude, twist.

    ## Observation Space
    As ``HoverEnv``; the sets with the way to the point, ``"station"`` and
    ``"airspeed_station"`` (18: inputs 16, 17 the point's offset in the heading frame), see
    it; with the default preset ("paper-12") the observation set is the seed's nine unless
    ``observations`` is given (``preset="station"``: "airspeed_station").

    ## Rewards
    Per control step, each also in ``info``: ``reward_altitude`` w1 / ((dz / tol)^2 + 1),
    ``reward_position`` w3 / ((dh / tol_h)^2 + (dz / tol)^2 + 1) (dh the horizontal distance
    from the point, w3 = 225, tol_h = ``task.position_tolerance``), ``reward_upright``
    w2 (body up . world up); ``reward_altitude_wide`` with ``task.w_wide`` > 0.

    ## Episode End
    As ``HoverEnv``: ``terminated`` on a ground touch or failure, ``truncated`` at
    ``episode.seconds``.

    ## Arguments
    As ``HoverEnv``: ``gymnasium.make("tombo/Station-v0", preset="station")`` takes the station
    preset's settings (its observations, tolerances, wind).

    ## Version History
    - v0: initial version.
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("task", "station")
        super().__init__(**kwargs)


class PathEnv(FlightEnv):
    """
    ## Description
    Path following: fly along a path of points in time, upright (``tombo.tasks.path``, beyond
    the seed; the pilot preset's task, which ``tombo train --preset pilot`` trains and
    ``tombo fly`` flies). Each episode draws a random path from the flight's start point, as
    training draws them (from the same distribution, ``task.path_*``: legs of random length,
    speed, turn and climb, a share holding their point; ``tombo.paths.random_paths``), or
    follows a given one (``path``). By
    default the pilot preset's settings: the real-size anax (18 actions), its observations
    (``"path"``), winds, turbulence and gusts drawn per episode, 15 s episodes.

    ## Action Space
    As ``HoverEnv`` for the anax: ``Box(-1, 1, (18,))``, the dragonfly commands
    (``setup.action_names``); 12 or 6 for the seed's flyer (``preset="paper-12"``).

    ## Observation Space
    The observation set's (``HoverEnv`` lists inputs 0-17; ``tombo.observations`` defines them
    all), with the path's point as the target: ``"path"`` and ``"airspeed_path"`` (21),
    ``"path_ahead"`` and ``"airspeed_path_ahead"`` (24), or any fixed-point set.

    | index  | observation                                               | range       |
    |--------|-----------------------------------------------------------|-------------|
    | 9      | altitude - the path point's altitude [m], clipped          | [-2, 2]     |
    | 16, 17 | the path point's offset, heading frame, clipped [m]        | [-2, 2]     |
    | 18, 19 | the path's horizontal velocity in the heading frame [m/s]  | (-inf, inf) |
    | 20     | the path's vertical velocity [m/s]                         | (-inf, inf) |
    | 21-23  | the same velocity ``observations.AHEAD`` s later (24 only) | (-inf, inf) |

    The point is the path's at the control step's start (as ``tombo.sim`` shows a moving
    target).

    ## Rewards
    Per control step, the task's terms at the state after the step, each also in ``info`` as
    ``reward_<term>``: ``reward_altitude`` (from the path point's altitude), ``reward_position``
    w3 g / ((dh / tol_h)^2 + (dz / tol)^2 + 1) (the distance from the path's point at the
    step's end), ``reward_upright``; where weighted, ``reward_velocity`` (the flyer's mean
    velocity over ``task.velocity_window`` against the path's, from the step a whole window
    after the start), ``reward_altitude_wide`` and the natural-flight costs as ``HoverEnv``
    has them, the spin cost counted from the heading rate the path asks for
    (``PathTask.asked_rate``). An episode's return is the task's fitness of the same flight
    along the same path where it does not touch down (tested; after a touch, which ends the
    episode, training goes on scoring the landed state, as for ``HoverEnv``).
    ``info["path_distance_m"]``: the distance from the path's
    point after the step (``tombo fly``'s ``path_rmse_m`` is its RMS).

    ## Starting State
    Without ``path``: the preset's random start (``[start]``), its wind, and a random path
    from the start point (its first second holds the start point). With a path: its first
    point, level, at rest, heading along the path (as ``tombo fly``; no start is drawn); past
    the path's end its last point holds. ``reset``'s info has the episode's path
    (``info["path"]``, a ``tombo.paths.FlightPath``).

    ## Episode End
    As ``HoverEnv``: ``terminated`` on a ground touch or failure, ``truncated`` at
    ``episode.seconds`` (with ``path`` and no ``seconds``: the path's duration). The length is
    the environment's: a path given at ``reset`` is flown for that long (a longer one is cut
    short, a shorter one's last point held), and the vector env's autoreset flies the
    environment's path (or a random one) again, not the last reset's.

    ## Arguments
    As ``HoverEnv``'s, with ``preset`` ("pilot") and ``path`` (None): a
    ``tombo.paths.FlightPath`` or a .csv/.json file of one (``tombo fly``'s format) for every
    episode; ``reset(options={"path": ...})`` gives one episode another. ``task="forward"``:
    straight paths at ``task.forward_speed`` along ``task.forward_heading``.

    ## Version History
    - v0: initial version.
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("task", "path")
        kwargs.setdefault("preset", "pilot")
        super().__init__(**kwargs)
