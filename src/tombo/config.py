"""Training configuration: typed sections, TOML presets and files, overrides, checked key by key.

    config = load(preset="paper-12", path="my.toml", overrides={"generations": 10})
    text = dumps(config)                  # the resolved config, as a run directory saves it

Each section of a config is a frozen dataclass owned by the component it configures; its
fields are the section's keys, their defaults the defaults, their docstrings the docs
(docs/config.md is generated from them), and its ``__post_init__`` checks their values:

=============  ===================================================================
section        owner
=============  ===================================================================
(top level)    :class:`Training` (here): preset, seed, generations, population, ...
[episode]      :class:`Episode` (here): the flight, its variation, the validation
[start]        ``tombo.variation.Start``: each flight's drawn start
[task]         ``tombo.tasks.TaskName`` and the fields of every task in ``TASKS``
[network]      ``tombo.controllers.ann.NetworkSpec``
[model]        ``tombo.model.ModelConfig`` (but its ``air``: the [air] section)
[air]          ``tombo.air.AirConfig``
[wind]         ``tombo.wind.WindSettings``
[curriculum]   ``tombo.variation.Curriculum``: the wind's ramp
[ga], [cmaes]  ``tombo.optimizers``' ``GAParams``, ``CMAESParams`` (but ``population``)
=============  ===================================================================

A class's ``CHOICES`` (field -> allowed values) are the choices of the command line, the docs
and the checks. The presets are TOML files of package data (``src/tombo/presets/NAME.toml``,
the keys that differ from the defaults; ``extends = "other"`` starts from another preset).

``load`` returns the plain nested dict (``config["episode"]["seconds"]``) that the library
reads, each value checked against its field's type and choices, then each section built once
from its dataclass; a bad key or value is a :class:`ConfigError` naming the key and what is
allowed (the command line: exit status 2). ``dumps`` writes it with tomli-w.

How to add a config key (two minutes):

1. Add a field to the section's owner dataclass (table above), with its default and a
   docstring on the line below it (``seed §N: ...`` for a value from the seed); a choice goes
   into the class's ``CHOICES``; a range check into its ``__post_init__`` (naming the key).
2. Read it where it is used: ``config["section"]["key"]`` (a dataclass built from the section
   gets it by itself). A preset that sets it: ``src/tombo/presets/NAME.toml``.
3. ``make docs`` (docs/config.md, docs/cli.md) and ``pytest tests/test_config*.py
   tests/test_reference.py``. A new section: one line in ``owners()``; a new preset: one file.

Run directories written before the typed config load unchanged: their config.toml has a
subset of today's keys (a key added since takes its default, which leaves the run as it was).
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import math
import textwrap
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

from tombo.tables import to_dataclass

DEFAULT_PRESET = "paper-12"


class ConfigError(ValueError):
    """A bad config: the message names the key and what is allowed."""


# ----------------------------------------------------------------------------- the sections


@dataclasses.dataclass(frozen=True)
class Training:
    """The top-level keys: what is trained, how long, where."""

    preset: str = DEFAULT_PRESET
    """The preset the config starts from (src/tombo/presets/NAME.toml)."""
    seed: int = 0
    """The training seed: the same seed gives bit-identical results."""
    generations: int = 120
    """seed §5: the 12-output model at 120 generations (Fig. 5)."""
    population: int = 50
    """seed §4.1: population 50."""
    optimizer: str = "ga"
    """seed §4.1: a genetic algorithm (tombo.optimizers; its parameters: [ga], [cmaes])."""
    threads: int = 0
    """Simulation threads; 0: every core this process may use."""
    backend: str = "local"
    """Where the episodes fly: local (one batch), or ray (slices on Ray workers)."""
    ray_address: str = ""
    """"" starts a local Ray instance; else host:port of a cluster."""
    init: str = ""
    """Beyond the seed: a controller file (or run directory) whose network starts the search
    (CMA-ES's first mean; the GA's first population: it and its neighbours), its inputs moved
    by name onto this config's observation set (tombo.controllers.ann.transfer); "": none."""

    CHOICES: ClassVar[dict[str, tuple]] = {"backend": ("local", "ray")}  # (+ preset, optimizer)

    def __post_init__(self):
        for key, least in (("generations", 1), ("population", 2)):
            if getattr(self, key) < least:
                raise ConfigError(f"config key {key!r} must be >= {least}, got "
                                  f"{getattr(self, key)}")
        if self.threads < 0:
            raise ConfigError(f"config key 'threads' must be >= 0 (0: all cores), got "
                              f"{self.threads}")


@dataclasses.dataclass(frozen=True)
class Episode:
    """``[episode]``: one evaluation flight, how an individual's flights make its fitness
    (training under variation, docs/beyond.md), and which controller is kept."""

    seconds: float = 5.0
    """seed §5: 5 s of simulated flight per evaluation."""
    control_dt: float = 0.01
    """[s] 100 Hz control, from the convergence study."""
    after_touch: str = "hold"
    """hold: a landed dragonfly keeps its landing state; simulate: it flies on."""
    evaluations: int = 1
    """Beyond the seed: flights per individual and generation (seed: 1)."""
    aggregate: str = "mean"
    """How an individual's flights make one fitness: their mean, or a quantile."""
    quantile: float = 0.25
    """The quantile of aggregate = "quantile" (a low one: robust)."""
    keep: str = "best"
    """best.npz: "best", the fittest genome of all generations (seed: the GA's best);
    "latest", the fittest of the latest generation; "mean", CMA-ES's mean after the latest
    generation; "validated", CMA-ES's mean with the best score on fixed validation flights
    (tombo.validation). Where every generation flies other conditions (wind draws, a
    curriculum), fitness of different generations cannot be compared, and one generation's
    best is picked by two noisy flights: the mean is the sturdier estimate."""
    validate_every: int = 2
    """keep = "validated": validate every this many generations from the curriculum's end
    (and at the last generation)."""
    validation_flights: int = 4
    """keep = "validated": random starts of the validation, each flown once in still air and
    once in the full wind."""
    validation_seconds: float = 30.0
    """keep = "validated": [s] of each validation flight."""
    validation_wind: str = "draws"
    """keep = "validated": the validation's wind flights in the training's wind draws
    ("draws"), or the same draws with every steady wind at the top of wind.random_speed
    ("top": the strongest wind training meets)."""

    CHOICES: ClassVar[dict[str, tuple]] = {
        "after_touch": ("hold", "simulate"),
        "aggregate": ("mean", "quantile"),
        "keep": ("best", "latest", "mean", "validated"),  # tombo.keep.KEEPS
        "validation_wind": ("draws", "top"),
    }

    def __post_init__(self):
        for key in ("seconds", "validation_seconds"):
            if getattr(self, key) <= 0:
                raise ConfigError(f"config key 'episode.{key}' must be > 0")
        for key in ("evaluations", "validate_every", "validation_flights"):
            if getattr(self, key) < 1:
                raise ConfigError(f"config key 'episode.{key}' must be >= 1")
        if not 0.0 <= self.quantile <= 1.0:
            raise ConfigError("config key 'episode.quantile' must be in [0, 1]")


# the owners' fields that are not keys of their section (they are keys elsewhere)
ELSEWHERE = {"model": ("air",), "ga": ("population",), "cmaes": ("population",)}


def owners() -> dict[str, tuple[type, ...]]:
    """Section ("" for the top level) -> the dataclasses whose fields are its keys."""
    from tombo import air, model, tasks, variation, wind
    from tombo.controllers import ann
    from tombo.optimizers import CMAESParams, GAParams

    return {
        "": (Training,),
        "episode": (Episode,),
        "start": (variation.Start,),
        "task": (tasks.TaskName, *tasks.TASKS.values()),
        "network": (ann.NetworkSpec,),
        "model": (model.ModelConfig,),
        "air": (air.AirConfig,),
        "wind": (wind.WindSettings,),
        "curriculum": (variation.Curriculum,),
        "ga": (GAParams,),
        "cmaes": (CMAESParams,),
    }


@dataclasses.dataclass(frozen=True)
class Key:
    """One config key, as its owner's field defines it."""

    path: str  # "seed", "episode.seconds"
    default: Any  # as TOML gives it (a tuple field: a list)
    kind: type  # bool, int, float, str or list (of numbers)
    size: int  # a list's length
    doc: str
    choices: tuple
    owner: type

    def check(self, value: Any) -> Any:
        """``value`` as this key holds it (an int may stand for a float), or ConfigError."""
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if self.kind is bool:
            ok = isinstance(value, bool)
        elif self.kind is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif self.kind is float:
            ok = number and math.isfinite(value)
            value = float(value) if ok else value
        elif self.kind is str:
            ok = isinstance(value, str)
        else:
            ok = (isinstance(value, list) and len(value) == self.size
                  and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value))
            value = [float(v) for v in value] if ok else value
        if not ok:
            kind = {bool: "true or false", int: "an integer", float: "a finite number",
                    str: "a string", list: f"a list of {self.size} numbers"}[self.kind]
            raise ConfigError(f"config key {self.path!r} must be {kind}, got {value!r}")
        if self.choices and value not in self.choices:
            allowed = ", ".join(repr(c) for c in self.choices)
            raise ConfigError(f"config key {self.path!r} must be one of {allowed}, got "
                              f"{value!r}")
        return value


_KINDS = {"bool": bool, "int": int, "float": float, "str": str}


def _kind(cls: type, f: dataclasses.Field) -> type:
    name = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    if name.startswith("tuple["):
        return list
    if name not in _KINDS:
        raise TypeError(f"{cls.__name__}.{f.name}: a config key is bool, int, float, str or a "
                        f"tuple of floats, not {name}")
    return _KINDS[name]


def field_docs(cls: type) -> dict[str, str]:
    """Field -> its docstring (the string on the line below it), through the base classes."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        except (OSError, TypeError):  # no source (the keys stay, without their docs)
            continue
        for node, after in zip(body, [*body[1:], None], strict=True):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                    and isinstance(after.value.value, str)):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


@functools.cache
def keys() -> dict[str, Key]:
    """Every config key by its dotted path, in the order of the sections and their fields."""
    from tombo import optimizers

    out: dict[str, Key] = {}
    extra = {"preset": tuple(PRESETS), "optimizer": tuple(optimizers.OPTIMIZERS)}
    for section, classes in owners().items():
        for cls in classes:
            docs, choices = field_docs(cls), {**getattr(cls, "CHOICES", {})}
            for f in dataclasses.fields(cls):
                path = f"{section}.{f.name}" if section else f.name
                if f.name in ELSEWHERE.get(section, ()):
                    continue
                default = _toml_value(f.default if f.default_factory is dataclasses.MISSING
                                      else f.default_factory())
                if path in out:  # a field that several tasks share: the same key
                    if out[path].default != default:
                        raise TypeError(f"{cls.__name__}.{f.name}: default {default!r} "
                                        f"differs from {out[path].owner.__name__}'s")
                    continue
                out[path] = Key(path, default, _kind(cls, f),
                                len(default) if isinstance(default, list) else 0,
                                docs.get(f.name, ""),
                                tuple(extra.get(path) or choices.get(f.name, ())), cls)
    return out


def _toml_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def sections() -> tuple[str, ...]:
    """The sections' names (not the top level), in order."""
    return tuple(s for s in owners() if s)


def defaults() -> dict[str, Any]:
    """The defaults as a config dict (a fresh one): the seed's experiment."""
    config: dict[str, Any] = {}
    for key in keys().values():  # the top-level keys first, then one table per section
        *where, name = key.path.split(".")
        node = config.setdefault(where[0], {}) if where else config
        node[name] = list(key.default) if isinstance(key.default, list) else key.default
    return config


def choices(path: str) -> tuple:
    """The values allowed for the key ``path`` ("air.mode"); () where any value of its type is."""
    return keys()[path].choices


def doc(path: str) -> str:
    return keys()[path].doc


# ----------------------------------------------------------------------------- the presets


def _read_presets() -> dict[str, dict[str, Any]]:
    """src/tombo/presets/*.toml by name (sorted), each with ``extends`` resolved."""
    files = sorted((p for p in resources.files("tombo").joinpath("presets").iterdir()
                    if p.name.endswith(".toml")), key=lambda p: p.name)
    raw = {p.name[:-len(".toml")]: tomllib.loads(p.read_text()) for p in files}

    def resolved(name: str, seen: tuple[str, ...] = ()) -> dict[str, Any]:
        values = dict(raw[name])
        base = values.pop("extends", None)
        if base is None:
            return values
        if base not in raw or base in seen:
            raise RuntimeError(f"preset {name}: extends {base!r}, not another preset")
        out = resolved(base, (*seen, name))
        for key, value in values.items():
            out[key] = {**out.get(key, {}), **value} if isinstance(value, dict) else value
        return out

    return {name: resolved(name) for name in raw}


PRESETS: dict[str, dict[str, Any]] = _read_presets()


# ----------------------------------------------------------------------------- loading


def _merge(base: dict, update: dict, where: str = "") -> None:
    known = keys()
    for key, value in update.items():
        path = f"{where}{key}"
        if key not in base:
            allowed = ", ".join(sorted(base))
            raise ConfigError(f"unknown config key {path!r}; allowed here: {allowed}")
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise ConfigError(f"config key {path!r} is a section ([{path}]), not a value")
            _merge(base[key], value, f"{path}.")
        else:
            base[key] = known[path].check(value)


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    """{"episode.seconds": 5} -> {"episode": {"seconds": 5}}."""
    nested: dict[str, Any] = {}
    for key, value in flat.items():
        node = nested
        *parts, last = key.split(".")
        for s in parts:
            node = node.setdefault(s, {})
        node[last] = value
    return nested


def override(item: str) -> tuple[str, Any]:
    """``--set``'s ``KEY=VALUE`` as (key, value): the value read as TOML, or a bare word as a
    string; ValueError where there is no ``=``."""
    key, sep, value = item.partition("=")
    if not sep:
        raise ValueError(f"expected KEY=VALUE, got {item!r}")
    try:
        return key.strip(), tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key.strip(), value  # a bare word: a string


def load(preset: str | None = None, path: str | Path | None = None,
         overrides: dict[str, Any] | None = None, *, text: str | None = None) -> dict[str, Any]:
    """Defaults, then the preset, then the TOML file (or text), then the overrides (dotted
    keys); checked key by key, then section by section (:func:`validate`)."""
    config = defaults()
    file_values: dict[str, Any] = {}
    if path is not None or text is not None:
        try:
            file_values = tomllib.loads(Path(path).read_text() if text is None else text)
        except FileNotFoundError:
            raise ConfigError(f"config file {path} not found") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise ConfigError(f"config file {path or ''} is not valid TOML: {e}") from None
    name = preset or file_values.get("preset") or DEFAULT_PRESET
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; allowed: {', '.join(PRESETS)}")
    _merge(config, PRESETS[name])
    config["preset"] = name
    _merge(config, {k: v for k, v in file_values.items() if k != "preset"})
    _merge(config, _nest(overrides or {}))
    validate(config)
    return config


def validate(config: dict[str, Any]) -> None:
    """Build every section once from its dataclass, so that a bad value fails here, naming its
    key; then the checks across sections."""
    from tombo import optimizers, variation

    top = {k: v for k, v in config.items() if not isinstance(v, dict)}
    builders = {
        "": lambda: to_dataclass(Training, top),
        "episode": lambda: to_dataclass(Episode, config["episode"]),
        "start": lambda: to_dataclass(variation.Start, config["start"]),
        "curriculum": lambda: to_dataclass(variation.Curriculum, config["curriculum"]),
        "model": lambda: model_config(config),
        "air": lambda: wing_geoms(config),
        "wind": lambda: wind_config(config),
        "task": lambda: task(config),
        "network": lambda: network_spec(config),
        config["optimizer"]: lambda: optimizer(config, dim=network_spec(config).size),
    }
    for section, build in builders.items():
        try:
            build()
        except ConfigError:
            raise
        except (ValueError, TypeError) as e:
            message = str(e)
            raise ConfigError(message if message.startswith("config key ") or not section
                              else f"[{section}]: {message}") from None
    keep = config["episode"]["keep"]
    if keep in ("mean", "validated") and not optimizers.mean_based(config["optimizer"]):
        means = " or ".join(repr(n) for n in optimizers.OPTIMIZERS if optimizers.mean_based(n))
        raise ConfigError(f"config key 'episode.keep' = '{keep}' needs optimizer {means} ("
                          f"optimizer '{config['optimizer']}' has no mean); use 'best' or 'latest'")
    w = config["wind"]
    if w["turbulence"] == "wind" and w["turbulence_scale"] != 1.0:
        raise ConfigError("config key 'wind.turbulence_scale' scales a named turbulence level; "
                          "turbulence 'wind' follows the wind speed: scale the winds instead")
    if config["task"]["name"] in ("path", "forward") and config["backend"] == "ray":
        raise ConfigError(f"task '{config['task']['name']}' flies each flight along its own path, "
                          "which the ray backend cannot pass to its workers yet; use backend "
                          "'local'")
    # the flyer's commands decide the network's outputs (tombo.controllers.ann)
    dragonfly = config["model"]["flyer"] != "seed"
    if dragonfly != (config["network"]["outputs"] == 18):
        raise ConfigError(f"config key 'network.outputs' = {config['network']['outputs']} does "
                          f"not fit model.flyer '{config['model']['flyer']}': use 18 for a "
                          "flyer with dragonfly commands (anax), 12 or 6 for the seed's")


# ----------------------------------------------------------------------------- the parts


def model_config(config: dict[str, Any]):
    from tombo.air import AirConfig
    from tombo.model import ModelConfig

    return ModelConfig(**config["model"], air=AirConfig(**config["air"]))


def wing_geoms(config: dict[str, Any]) -> None:
    """Where ``air.wings`` names geoms: compile the model once, so that a name that is not a
    box geom of it fails here, named by tombo.air."""
    if config["air"]["wings"].split():
        from tombo.model import build_model

        try:
            build_model(model_config(config))
        except ValueError as e:
            reason = str(e).split("tombo.air: ")[-1]
            raise ConfigError(f"config key 'air.wings': {reason}") from None


def wind_config(config: dict[str, Any]):
    """The fixed wind of the config's ``[wind]`` (:class:`tombo.wind.WindSettings`)."""
    from tombo.wind import WindSettings

    return WindSettings(**config["wind"]).config()


def task(config: dict[str, Any]):
    from tombo import tasks

    return tasks.from_section(config["task"])


def network_spec(config: dict[str, Any]):
    from tombo.controllers.ann import NetworkSpec

    return NetworkSpec(**config["network"])


def optimizer(config: dict[str, Any], dim: int, start=None):
    """The config's optimizer; ``start``: the genome the search begins from (``init``)."""
    from tombo import optimizers

    name = config["optimizer"]
    return optimizers.make(name, dim, population=config["population"], start=start,
                           **config[name])


# ----------------------------------------------------------------------------- TOML


def loads(text: str) -> dict[str, Any]:
    """A config from TOML text (a saved config.toml)."""
    return load(text=text)


def identity(config: dict[str, Any]) -> str:
    """What decides a run's results: the config but the thread count and ``model.visuals``
    (what is drawn, never simulated)."""
    model = {**config["model"], "visuals": True} if "model" in config else None
    return dumps({**config, "threads": 0, **({"model": model} if model else {})})


def dumps(config: dict[str, Any]) -> str:
    """The config as TOML (top-level keys first, then one table per section), by tomli-w."""
    import tomli_w

    return tomli_w.dumps(config)


def _toml(value: Any) -> str:
    """One value as TOML writes it, on one line (the docs' tables)."""
    import tomli_w

    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return tomli_w.dumps({"v": value})[len("v = "):].rstrip("\n")
