"""The population on a Ray cluster: each worker flies one slice in its own batch.

    from tombo import config as cfg
    from tombo.backends.ray import RayEvaluator
    config = cfg.load(overrides={"backend": "ray"})
    with RayEvaluator(config, population=50) as ev:          # a local Ray instance, loopback
        result = ev.run(controller, 5.0, seed=0)              # controller: a tombo MLP
    RayEvaluator(config, 50, address="10.0.0.5:6379")         # an existing cluster

``ray`` is an optional extra (``pip install 'tombo[ray]'``), imported only here. Each worker
is a Ray actor holding one CPU: it imports tombo (which loads the engine plugins), builds the
model from the config and keeps a one-thread :class:`tombo.sim.Evaluator` for its slice of the
population (slices as equal as possible, in population order). :meth:`RayEvaluator.run` takes
the arguments of :meth:`tombo.sim.Evaluator.run`; it ships the networks' weights (not a Python
callable) and each slice's share of ``sim.individual_seeds(seed, population)``, so the result,
the slices' results put back in population order, is bit-identical to the local backend's.

Without an address a local Ray instance is started with every core this process may use, bound
to the loopback interface only (127.0.0.1: the GCS, the raylet, the object manager and the
workers; no dashboard), and shut down by :meth:`RayEvaluator.close`. With an address (``host:
port`` of a running cluster, e.g. from ``ray start --head``) the evaluator connects to it and
``close`` only disconnects. If Ray is already initialised in this process, that connection is
used and left open. On a cluster every node needs the same tombo and MuJoCo installed.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import threading
from collections.abc import Callable

import numpy as np

from tombo import sim
from tombo.controllers.ann import MLP

LOOPBACK = "127.0.0.1"
_LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
POLL_S = 0.2  # how often run() asks the workers how far they are, when it reports progress


def import_ray():
    """The ``ray`` module, or an ImportError that says how to install it."""
    try:
        import ray
    except ImportError as e:
        raise ImportError("the ray backend needs the ray package: pip install 'tombo[ray]' "
                          f"(or pip install 'ray>=2.9'); importing it failed: {e}") from e
    return ray


def slices(population: int, workers: int) -> list[tuple[int, int]]:
    """``workers`` contiguous (start, stop) slices of the population, sizes differing by <= 1."""
    if not 1 <= workers <= population:
        raise ValueError(f"workers must be 1..{population} (the population), got {workers}")
    size, extra = divmod(population, workers)
    bounds = np.cumsum([0] + [size + (i < extra) for i in range(workers)])
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _host(address: str) -> str:
    hostport = address.split("://", 1)[-1]
    host = hostport.rsplit(":", 1)[0] if hostport.count(":") == 1 else hostport
    if hostport.startswith("["):  # [::1]:6379
        host = hostport[1:].split("]", 1)[0]
    return host


@contextlib.contextmanager
def _loopback_node():
    """Let Ray take loopback as this node's address.

    On Linux Ray turns a loopback ``_node_ip_address`` (and a loopback cluster address) into the
    host's outward address; only where it thinks clusters are unsupported (its constant
    ``ENABLE_RAY_CLUSTER``, false on macOS and Windows) does it keep 127.0.0.1. The constant is
    read when the node's address is resolved, so it is switched off for ``ray.init`` only.
    ``start_local`` checks the outcome, so a Ray without the constant fails loudly instead of
    listening on the network.
    """
    try:
        from ray._private import ray_constants
    except ImportError:  # a Ray without the private module: start_local's check decides
        yield
        return
    saved = getattr(ray_constants, "ENABLE_RAY_CLUSTER", True)
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = saved


def _init_args() -> dict:
    # log_to_driver: the workers' output stays in Ray's session logs, not in tombo's terminal
    return {"log_to_driver": False, "configure_logging": True, "logging_level": logging.WARNING}


def start_local(num_cpus: int | None = None) -> str:
    """Start a Ray instance in this process, bound to 127.0.0.1 only; its address (host:port).

    ``num_cpus``: the CPUs it offers (default: the cores this process may use). Shut it down
    with ``ray.shutdown()``.
    """
    ray = import_ray()
    if ray.is_initialized():
        raise RuntimeError("Ray is already initialised in this process")
    n = sim.default_threads() if num_cpus is None else int(num_cpus)
    with _loopback_node():
        # address="local": a new instance even when RAY_ADDRESS names a cluster
        ray.init(address="local", num_cpus=n, include_dashboard=False,
                 _node_ip_address=LOOPBACK, **_init_args())
    address = ray.get_runtime_context().gcs_address
    hosts = {_host(address), ray.util.get_node_ip_address()}
    hosts |= {node["NodeManagerAddress"] for node in ray.nodes() if node.get("Alive")}
    if hosts != {LOOPBACK}:
        ray.shutdown()
        raise RuntimeError(f"the local Ray instance did not bind to {LOOPBACK} only (it used "
                           f"{', '.join(sorted(hosts))}); start a cluster yourself "
                           "(ray start --head --node-ip-address ...) and pass its address")
    return address


def connect(address: str) -> str:
    """Connect this process to the Ray cluster at ``address``; the cluster's address."""
    ray = import_ray()
    local = _host(address) in _LOCAL_HOSTS
    with _loopback_node() if local else contextlib.nullcontext():
        ray.init(address=address, **_init_args())
    return ray.get_runtime_context().gcs_address


class _Worker:
    """A Ray actor: one slice of the population in its own one-thread batch."""

    def __init__(self, config: dict, population: int, control_dt: float):
        from tombo import config as cfg
        from tombo.model import build_model  # (tombo.air) loads the engine plugins

        model = build_model(cfg.model_config(config))
        self.evaluator = sim.Evaluator(model, population, threads=1, control_dt=control_dt)
        self.time = 0.0
        self._lock = threading.Lock()

    def ready(self) -> int:
        return self.evaluator.population

    def progress(self) -> float:
        return self.time

    def run(self, request: sim.Request, model_xml: str) -> sim.Result:
        def progress(t: float) -> None:
            self.time = t

        with self._lock:  # one run at a time (the actor also answers progress() meanwhile)
            self.time = 0.0
            self.evaluator.model_xml = model_xml
            return self.evaluator.run(request, progress=progress)


class RayEvaluator:
    """:class:`tombo.sim.Evaluator`'s interface, with the population in slices on Ray workers.

    Args:
      config: a tombo config (``tombo.config.load``): the workers build the model from its
        ``[model]`` and ``[air]`` sections and step at ``episode.control_dt``.
      population: individuals per evaluation.
      address: ``host:port`` of a running Ray cluster; None starts a local instance bound to
        127.0.0.1 (or uses the Ray this process is already connected to).
      workers: how many actors (each holds one CPU; default: the cluster's CPUs, at most the
        population). More workers than CPUs share them.
      start_timeout: seconds to wait for the workers to start (the cluster may be busy).
    """

    def __init__(self, config: dict, population: int, address: str | None = None,
                 workers: int | None = None, *, start_timeout: float = 300.0):
        ray = import_ray()
        if population < 1:
            raise ValueError(f"population must be >= 1, got {population}")
        from tombo import config as cfg
        from tombo.model import build_model

        self.config = copy.deepcopy(config)
        self.model = build_model(cfg.model_config(config))
        self.population = int(population)
        self.control_steps = sim._steps(config["episode"]["control_dt"], self.model.opt.timestep,
                                        "control_dt")
        self.control_dt = self.control_steps * self.model.opt.timestep
        self.model_xml = ""
        self.started = False  # this evaluator started the Ray instance
        self._initialised = False  # this evaluator called ray.init (so close() undoes it)
        self._workers: list = []
        if ray.is_initialized():
            current = ray.get_runtime_context().gcs_address
            if address not in (None, "", "auto") and not _same_address(address, current):
                raise RuntimeError(f"this process is already connected to the Ray cluster at "
                                   f"{current}, not {address}")
            self.address = current
        elif address:
            self.address = connect(address)
            self._initialised = True
        else:
            self.address = start_local()
            self._initialised = self.started = True
        try:
            cpus = float(ray.cluster_resources().get("CPU", 0.0))
            n = min(self.population, max(1, int(cpus))) if workers is None else int(workers)
            self.slices = slices(self.population, n)
            self.workers = n
            share = 1.0 if cpus <= 0 or cpus >= n else cpus / n
            actor = ray.remote(_Worker).options(num_cpus=share, max_concurrency=2)
            self._workers = [actor.remote(self.config, b - a, float(self.control_dt))
                             for a, b in self.slices]
            try:
                ray.get([w.ready.remote() for w in self._workers], timeout=start_timeout)
            except ray.exceptions.GetTimeoutError:
                raise RuntimeError(
                    f"{n} Ray workers did not start within {start_timeout:g} s (the cluster at "
                    f"{self.address} has {cpus:g} CPUs; each worker takes {share:g})") from None
        except BaseException:
            self.close()
            raise

    def run(self, request: sim.Request | MLP, seconds: float | None = None, *,
            progress: Callable[[float], None] | None = None, **options) -> sim.Result:
        """:meth:`tombo.sim.Evaluator.run` on the workers, each flying its slice of the
        request (:meth:`tombo.sim.Request.take`); the same result for the same seed.

        The controller must be a :class:`tombo.controllers.ann.MLP` (its weights travel to
        the workers). ``progress`` is called with the simulated time the slowest worker has
        reached, polled every ``POLL_S`` s, and finally with the episode's end. Failures are
        listed by time, then index.
        """
        ray = import_ray()
        if not self._workers:
            raise RuntimeError("this RayEvaluator is closed")
        if seconds is not None:
            options["seconds"] = seconds
        r = sim.Request.of(request, options)
        if not isinstance(r.controller, MLP):
            raise TypeError("the ray backend evaluates tombo.controllers.ann.MLP controllers "
                            f"(their weights are sent to the workers), got "
                            f"{type(r.controller).__name__}; use sim.Evaluator for others")
        r = r.validated(self.population, self.model, self.control_dt)
        refs = [w.run.remote(r.take(a, b), self.model_xml)
                for w, (a, b) in zip(self._workers, self.slices, strict=True)]
        if progress is not None:
            self._report(refs, progress)
        parts: list[sim.Result] = ray.get(refs)
        if progress is not None:
            progress(float(parts[0].time[-1]))
        return self._merge(parts, r.seeds)

    def _report(self, refs: list, progress: Callable[[float], None]) -> None:
        ray = import_ray()
        reached = 0.0
        pending = list(refs)
        while pending:
            _, pending = ray.wait(pending, num_returns=len(pending), timeout=POLL_S)
            if not pending:
                return
            busy = [w for w, r in zip(self._workers, refs, strict=True) if r in pending]
            t = min(ray.get([w.progress.remote() for w in busy]))
            if t > reached:
                reached = t
                progress(t)

    def _merge(self, parts: list[sim.Result], seeds: np.ndarray) -> sim.Result:
        def cat(name: str) -> np.ndarray:
            return np.concatenate([getattr(p, name) for p in parts])

        failures: list[sim.Failure] = []
        trajectories = {}
        for p, (a, _) in zip(parts, self.slices, strict=True):
            failures += [sim.Failure(f.index + a, f.time, f.message) for f in p.failures]
            for i, trajectory in p.trajectories.items():
                trajectory.meta["individual"] = i + a
                trajectories[i + a] = trajectory
        failures.sort(key=lambda f: (f.time, f.index))
        return sim.Result(parts[0].time, cat("altitude"), cat("up_dot"), cat("airtime"),
                          cat("touched"), cat("failed"), failures, dict(sorted(
                              trajectories.items())), seeds, cat("horizontal"), cat("power"),
                          parts[0].body_mass,
                          target=None if parts[0].target is None else cat("target"),
                          commands=cat("commands"), yaw_rate=cat("yaw_rate"),
                          heading=cat("heading"))

    def close(self) -> None:
        """Stop the workers; shut down the Ray instance if this evaluator started it (or
        disconnect from the cluster it connected to)."""
        try:
            ray = import_ray()
        except ImportError:
            return
        for w in self._workers:
            with contextlib.suppress(Exception):
                ray.kill(w)
        self._workers = []
        if self._initialised and ray.is_initialized():
            ray.shutdown()
        self._initialised = False

    def __enter__(self) -> RayEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _same_address(a: str, b: str) -> bool:
    def norm(address: str) -> str:
        host = _host(address)
        port = address.rsplit(":", 1)[-1]
        return f"{LOOPBACK if host in _LOCAL_HOSTS else host}:{port}"

    return norm(a) == norm(b)
