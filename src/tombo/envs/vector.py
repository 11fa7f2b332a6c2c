"""The native vector environment: N flights in one ``mujoco.batch`` (the batch training flies).

    envs = gymnasium.make_vec("tombo/Hover-v0", num_envs=64)     # this class
    obs, info = envs.reset(seed=0)       # flight i: what a single env gets from reset(seed=i)
    obs, reward, terminated, truncated, info = envs.step(actions)   # actions (64, 12)

Not N copies of a single environment: one ``tombo.envs.flights.Flights`` steps every flight
in one ``Batch.step`` call on all its threads, and the observations, rewards and commands are
computed for all N at once in numpy. Autoreset is Gymnasium's default, next-step
(``metadata["autoreset_mode"]`` = ``AutoresetMode.NEXT_STEP``): the step after a flight's
episode ended ignores that flight's action, starts its next episode (unseeded: from its own
generator, as a single env's ``reset()``) and returns its first observation with reward 0,
``terminated`` and ``truncated`` False and ``info["sim_seed"]``. ``reset(options={"reset_mask":
mask})`` resets only the flights where ``mask`` is True; for the path task,
``options={"path": p}`` gives those flights the path ``p`` (or a list: one per flight, None for
the environment's) for that episode, and ``info["path"]`` holds each reset flight's path.

Infos are Gymnasium's vector infos: each key an (N,) array with a boolean mask ``_key`` of the
flights it holds for (the step's ``reward_<term>``, ``time``, ``touched``, ``failed`` for the
flights that stepped; ``sim_seed`` for those that were reset).
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tombo import sim
from tombo.envs.env import RENDER_SIZE, as_path, env_path, spaces_of
from tombo.envs.flights import Flights, Setup


class FlightVectorEnv(VectorEnv):
    """``num_envs`` flights of one tombo task (``HoverEnv``'s arguments, and ``threads``: the
    batch's threads, default every core this process may use)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, task: str = "hover", *, threads: int | None = None,
                 render_mode: str | None = None, width: int = RENDER_SIZE[0],
                 height: int = RENDER_SIZE[1], path=None, **kwargs):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.path, kwargs["seconds"] = env_path(task, path, kwargs.get("seconds"))
        self.setup = Setup.resolve(task, **kwargs)
        self.flights = Flights(self.setup, self.num_envs, threads=threads,
                               track_path=render_mode is not None)
        self.single_observation_space, self.single_action_space = spaces_of(self.setup)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.setup.control_dt))}
        self.render_mode = render_mode
        self.render_size = (int(width), int(height))
        self._renderer = None
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = np.zeros(self.num_envs, dtype=bool)

    @property
    def task(self):
        return self.setup.task

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        """Start every flight (or those of ``options["reset_mask"]``) anew; ``seed`` s gives
        flight i the seed s + i, a list one seed (or None) per flight."""
        super().reset(seed=seed if isinstance(seed, int) else None)
        n = self.num_envs
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [None] * n if seed is None else [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int or a list of {n}, got {len(seeds)}")
        mask = np.ones(n, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (n,):
                raise ValueError(f"reset_mask must be ({n},) bool, got {mask.shape}")
        ids = np.flatnonzero(mask)
        given = (options or {}).get("path")
        if isinstance(given, list | tuple):
            if len(given) != n:
                raise ValueError(f"options['path'] must be one path or a list of {n} (None: "
                                 f"the environment's), got {len(given)}")
            given = [as_path(p) for p in given]
        else:
            given = [as_path(given)] * n
        info = self._reset(ids, [seeds[i] for i in ids], [given[i] for i in ids])
        return self.flights.obs.copy(), info

    def _reset(self, ids: np.ndarray, seeds: list[int | None],
               given: list | None = None) -> dict:
        sim_seeds = []
        for i, s in zip(ids, seeds, strict=True):
            if s is not None:
                self._rngs[i] = seeding.np_random(int(s))[0]
                sim_seeds.append(int(sim.individual_seeds(int(s), 1)[0]))
            else:
                if self._rngs[i] is None:
                    self._rngs[i] = seeding.np_random()[0]
                sim_seeds.append(None)
        given = [None] * len(ids) if given is None else given
        self.flights.reset(ids, [self._rngs[i] for i in ids], sim_seeds,
                           [self.path if p is None else p for p in given])
        self._autoreset[ids] = False
        self._started[ids] = True
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ids] = True
        if not len(ids):
            return {}
        info = {"sim_seed": self.flights.seeds.copy(), "_sim_seed": mask}
        if self.flights.follows:
            flown = np.full(self.num_envs, None, dtype=object)
            for i in ids:
                flown[i] = self.flights.flown[i]
            info["path"], info["_path"] = flown, mask.copy()
        return info

    def step(self, actions):
        if not self._started.all():
            raise RuntimeError("call reset() before step()")
        resetting = self._autoreset.copy()
        step = self.flights.step(np.asarray(actions, dtype=np.float64), ~resetting)
        stepped = ~resetting
        info: dict = {}
        for name, value in step.terms.items():
            info[f"reward_{name}"], info[f"_reward_{name}"] = value, stepped.copy()
        info["time"], info["_time"] = self.flights.k * self.setup.control_dt, stepped.copy()
        info["touched"], info["_touched"] = step.touched, stepped.copy()
        info["failed"], info["_failed"] = step.failed, stepped.copy()
        if step.distance is not None:
            info["path_distance_m"], info["_path_distance_m"] = step.distance, stepped.copy()
        if step.messages:
            failure = np.full(self.num_envs, None, dtype=object)
            has = np.zeros(self.num_envs, dtype=bool)
            for i, message in step.messages.items():
                failure[i], has[i] = message, True
            info["failure"], info["_failure"] = failure, has
        if resetting.any():
            ids = np.flatnonzero(resetting)
            info.update(self._reset(ids, [None] * len(ids)))
        self._autoreset = step.terminated | step.truncated
        return (self.flights.obs.copy(), step.reward, step.terminated.copy(),
                step.truncated.copy(), info)

    def render(self):
        """Every flight's frame (a tuple of (height, width, 3) uint8), "rgb_array" mode."""
        from tombo.envs.render import frames

        out = frames(self, range(self.num_envs))
        return None if out is None else tuple(out)

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
