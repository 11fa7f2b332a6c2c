"""The typed config: each section's keys, defaults, docs and choices come from its owner's
dataclass once; presets are TOML package data; a run directory written before the typed config
loads unchanged; no key is set by code that a user cannot set."""

import dataclasses
import tomllib
from pathlib import Path

import pytest

from tombo import config as cfg

ROOT = Path(__file__).resolve().parents[1]
OLD = ROOT / "tests" / "data" / "config-ca7fdc9"  # config.toml files written by main at ca7fdc9


def _flat(values: dict, where: str = "") -> dict:
    out = {}
    for k, v in values.items():
        out.update(_flat(v, f"{where}{k}.") if isinstance(v, dict) else {f"{where}{k}": v})
    return out


def test_every_key_is_an_owner_field_with_its_default_a_type_and_a_doc():
    owners = cfg.owners()
    seen = set()
    for section, classes in owners.items():
        for cls in classes:
            assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen, cls
            # the owner's own defaults are the config's: built with none given, it has them
            values = {f.name: getattr(cls(), f.name) for f in dataclasses.fields(cls)}
            for name, value in values.items():
                if name in cfg.ELSEWHERE.get(section, ()):
                    continue
                path = f"{section}.{name}" if section else name
                key = cfg.keys()[path]
                assert key.default == (list(value) if isinstance(value, tuple) else value), path
                assert key.doc, f"{cls.__name__}.{name} has no docstring"
                assert key.kind in (bool, int, float, str, list), path
                seen.add(path)
            for name in getattr(cls, "CHOICES", {}):
                assert name in values, (cls, name)  # a choice of a field that exists
    assert seen == set(cfg.keys())
    assert _flat(cfg.defaults()) == {p: k.default for p, k in cfg.keys().items()}


def test_a_field_docstring_is_found_and_a_comment_is_not_one():
    @dataclasses.dataclass(frozen=True)
    class Section:
        a: int = 1
        """A's doc,
        on two lines."""
        b: float = 2.0  # a comment, not a doc
        c: str = ""

        """a string after a blank line still follows c"""

    assert cfg.field_docs(Section) == {"a": "A's doc, on two lines.",
                                       "c": "a string after a blank line still follows c"}


def test_the_choices_are_the_registries_of_their_owners():
    from tombo import air, keep, observations, optimizers, tasks, wind
    from tombo.controllers import ann
    from tombo.optimizers import ga

    assert cfg.choices("optimizer") == tuple(optimizers.OPTIMIZERS)
    assert cfg.choices("preset") == tuple(cfg.PRESETS)
    assert cfg.choices("episode.keep") == tuple(keep.KEEPS)
    assert cfg.choices("network.observations") == tuple(observations.SETS)
    assert cfg.choices("network.outputs") == ann.OUTPUTS
    assert cfg.choices("task.name") == tuple(tasks.TASKS)
    assert cfg.choices("air.mode") == air.MODES and cfg.choices("wind.turbulence") == wind.LEVELS
    assert cfg.choices("ga.selection") == tuple(ga.SELECTIONS)


def test_the_command_line_takes_its_choices_and_defaults_from_the_keys():
    import argparse

    from tombo.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    train = {a.dest: a for a in sub.choices["train"]._actions}
    assert tuple(train["optimizer"].choices) == cfg.choices("optimizer")
    assert tuple(train["preset"].choices) == tuple(cfg.PRESETS)
    assert tuple(train["turbulence"].choices) == cfg.choices("wind.turbulence")
    assert "(paper-12: 120)" in train["generations"].help
    simulate = {a.dest: a for a in sub.choices["simulate"]._actions}
    assert simulate["points"].default == cfg.keys()["air.points"].default
    assert simulate["gust_at"].default == cfg.keys()["wind.gust_at"].default


def test_presets_are_toml_files_of_the_package_and_extends_merges_sections():
    folder = ROOT / "src" / "tombo" / "presets"
    assert sorted(p.stem for p in folder.glob("*.toml")) == sorted(cfg.PRESETS)
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "presets/*.toml" in pyproject["tool"]["setuptools"]["package-data"]["tombo"]
    assert any(d.startswith("tomli-w") for d in pyproject["project"]["dependencies"])
    robust = tomllib.loads((folder / "robust.toml").read_text())
    station = tomllib.loads((folder / "station.toml").read_text())
    assert station.pop("extends") == "robust"
    resolved = cfg.PRESETS["station"]
    for section, values in station.items():
        assert resolved[section] == {**robust.get(section, {}), **values}
    assert resolved["wind"] == robust["wind"]  # a section it does not name: robust's
    for name in cfg.PRESETS:
        assert cfg.load(preset=name)["preset"] == name  # every preset's keys are keys


# what each config.toml of main (ca7fdc9) was written from
OLD_RUNS = {
    "paper-12-g5.toml": ("paper-12", {"generations": 5}),
    "robust-g2.toml": ("robust", {"generations": 2, "population": 8, "episode.seconds": 1.0}),
    "station.toml": ("station", {}),
    "anax.toml": ("paper-12", {"model.flyer": "anax", "network.outputs": 18,
                               "wind.turbulence": "light"}),
}


@pytest.mark.parametrize("name", sorted(OLD_RUNS))
def test_a_config_toml_written_before_the_typed_config_loads_as_the_same_config(name):
    from tombo.train import _identity

    preset, overrides = OLD_RUNS[name]
    old = cfg.load(path=OLD / name)
    now = cfg.load(preset=preset, overrides=overrides)
    assert old == now
    assert _identity(old) == _identity(now)  # what resume and reproduce's reuse compare
    # the keys added since (these two with the typed config, more with later features) take
    # their defaults: old == now above
    added = set(_flat(now)) - set(_flat(tomllib.loads((OLD / name).read_text())))
    assert {"network.altitude_scale", "wind.turbulence_scale"} <= added


@pytest.mark.parametrize("preset", sorted(cfg.PRESETS))
def test_dumps_is_tomli_w_and_reads_back_identically(preset):
    import tomli_w

    config = cfg.load(preset=preset, overrides={"network.trim": [30, 0.9, 1.2]}
                      if preset == "paper-12" else {})
    text = cfg.dumps(config)
    assert text == tomli_w.dumps(config)
    assert cfg.loads(text) == config and tomllib.loads(text) == config


@pytest.mark.parametrize("turbulence", ["moderate", "wind"])
def test_the_curriculum_sets_only_keys_a_user_can_set(turbulence):
    from tombo import validation, variation

    config = cfg.load(preset="station", overrides={"wind.turbulence": turbulence})
    for generation in (0, 40, 50, 99):
        ramped = variation.at_generation(config, generation)
        assert set(_flat(ramped)) == set(cfg.keys()), generation
        assert cfg.loads(cfg.dumps(ramped)) == ramped  # and a value it may hold
        assert set(_flat(validation.still_config(ramped))) == set(cfg.keys())
    mid = variation.at_generation(config, 50)["wind"]
    assert 0.0 < mid["random_speed"][1] < 2.5
    # a named level's intensities ramp by the key; turbulence "wind" follows the ramped winds
    assert (0.0 < mid["turbulence_scale"] < 1.0) == (turbulence == "moderate")


def test_turbulence_scale_is_a_key_of_its_own():
    full = cfg.wind_config(cfg.load(overrides={"wind.turbulence": "moderate"}))
    half = cfg.wind_config(cfg.load(overrides={"wind.turbulence": "moderate",
                                               "wind.turbulence_scale": 0.5}))
    assert (half.dryden()[0] == 0.5 * full.dryden()[0]).all()
    assert (half.dryden()[1] == full.dryden()[1]).all()
    with pytest.raises(cfg.ConfigError, match="'wind.turbulence_scale' must be >= 0"):
        cfg.load(overrides={"wind.turbulence_scale": -1.0})
    with pytest.raises(cfg.ConfigError, match="turbulence 'wind' follows the wind speed"):
        cfg.load(overrides={"wind.turbulence": "wind", "wind.turbulence_scale": 0.5})


@pytest.mark.parametrize("overrides, message", [
    ({"ga.selection": "best"},
     "config key 'ga.selection' must be one of 'tournament', 'roulette', 'rank', got 'best'"),
    ({"cmaes.x0": "ones"}, "config key 'cmaes.x0' must be one of 'zeros', 'normal'"),
    ({"model.integrator": "RK4"}, "'model.integrator' must be one of 'Euler', 'implicit'"),
    ({"preset": "paper-7"}, "unknown preset 'paper-7'; allowed: dragonfly, paper-12, paper-6"),
    ({"task.w3": "high"}, "config key 'task.w3' must be a finite number, got 'high'"),
    ({"network.altitude_scale": True}, "'network.altitude_scale' must be a finite number"),
    ({"wind.random_speed": [0, 1, 2]}, "'wind.random_speed' must be a list of 2 numbers"),
    ({"wind.turbulence_scale": 0.5, "task.nme": 1},
     "unknown config key 'task.nme'; allowed here: forward_climb, forward_heading, "
     "forward_speed, hold_velocity_scale, name"),
])
def test_a_bad_key_or_value_names_the_key_and_what_is_allowed(overrides, message):
    with pytest.raises(cfg.ConfigError) as e:
        if "preset" in overrides:
            cfg.load(preset=overrides["preset"])
        else:
            cfg.load(overrides=overrides)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_a_bad_set_is_exit_status_2_naming_the_key(tmp_path, cli):
    out = cli("train", "--set", "ga.selection=best", "--out", tmp_path / "run", check=False)
    assert out.returncode == 2
    assert out.stderr.strip() == ("tombo: error: config key 'ga.selection' must be one of "
                                  "'tournament', 'roulette', 'rank', got 'best'")
    assert not (tmp_path / "run").exists()


def test_what_is_drawn_is_not_part_of_a_runs_identity():
    """model.visuals changes the pictures only: a run resumes or is reused with either value."""
    a = cfg.load(preset="paper-12")
    b = cfg.load(preset="paper-12", overrides={"model.visuals": False, "threads": 1})
    assert cfg.identity(a) == cfg.identity(b)
    assert cfg.identity(a) != cfg.identity(cfg.load(preset="paper-12", overrides={"seed": 1}))
    assert a["model"]["visuals"] is True and b["model"]["visuals"] is False  # not overwritten


def test_the_example_pilot_config_loads_on_the_pilot_preset():
    # examples/pilot_from_hover.toml (docs/flight-paths.md's command) is a valid config file
    path = Path(__file__).resolve().parents[1] / "examples" / "pilot_from_hover.toml"
    config = cfg.load(preset="pilot", path=path)
    assert config["network"]["observations"] == "airspeed_path"
    assert config["task"]["name"] == "path" and config["model"]["flyer"] == "anax"


def test_the_still_air_pilot_config_is_the_hover_one_without_wind_and_with_moving_legs():
    # examples/pilot_still_air.toml (docs/flight-paths.md): pilot_from_hover.toml with the
    # winds off and every random leg moving, nothing else changed
    still = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_still_air.toml")
    hover = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_from_hover.toml")
    a, b = _flat(still), _flat(hover)
    changed = {k for k in a.keys() | b.keys() if a.get(k) != b.get(k)}
    assert changed == {"curriculum.wind_from", "curriculum.ramp_generations",
                       "wind.random_speed", "wind.random_gust", "wind.turbulence",
                       "task.path_speed"}
    assert tuple(still["wind"]["random_speed"]) == (0.0, 0.0)
    assert still["wind"]["turbulence"] == "none" and still["wind"]["random_gust"] == 0.0
    assert tuple(still["task"]["path_speed"]) == (0.5, 1.5)


def test_the_hover_legs_pilot_config_is_the_still_air_one_with_hover_legs():
    # examples/pilot_hover_legs.toml (docs/flight-paths.md): pilot_still_air.toml with a
    # quarter of the random legs hovering, nothing else changed
    legs = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_hover_legs.toml")
    still = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_still_air.toml")
    a, b = _flat(legs), _flat(still)
    assert {k for k in a.keys() | b.keys() if a.get(k) != b.get(k)} == {"task.path_hover"}
    assert legs["task"]["path_hover"] == 0.25 and still["task"]["path_hover"] == 0.0


def test_the_ahead_pilot_config_is_the_still_air_one_with_hover_legs_and_the_path_ahead():
    # examples/pilot_ahead.toml (docs/flight-paths.md): pilot_still_air.toml with a tenth of
    # the random legs hovering and the 24-input set that shows the path's velocity ahead
    ahead = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_ahead.toml")
    still = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_still_air.toml")
    a, b = _flat(ahead), _flat(still)
    assert {k for k in a.keys() | b.keys() if a.get(k) != b.get(k)} == {
        "task.path_hover", "network.observations"}
    assert ahead["task"]["path_hover"] == 0.1
    assert ahead["network"]["observations"] == "airspeed_path_ahead"
    assert cfg.network_spec(ahead).inputs == 24


def test_the_no_altitude_pilot_config_is_the_still_air_one_blind_to_its_altitude():
    # examples/pilot_no_altitude.toml (docs/flight-paths.md): pilot_still_air.toml with the
    # network blind to its altitude, nothing else changed
    blind = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_no_altitude.toml")
    still = cfg.load(preset="pilot", path=ROOT / "examples" / "pilot_still_air.toml")
    a, b = _flat(blind), _flat(still)
    assert {k for k in a.keys() | b.keys() if a.get(k) != b.get(k)} == {
        "network.altitude_scale"}
    assert blind["network"]["altitude_scale"] == 0.0 and still["network"]["altitude_scale"] == 0.1
    assert cfg.network_spec(blind).altitude_scale == 0.0


def _example_against(name: str, base: str) -> tuple[dict, dict]:
    """examples/``name``.toml loaded on the pilot preset, and its keys that differ from
    examples/``base``.toml's (dotted: the value in ``name``)."""
    config = cfg.load(preset="pilot", path=ROOT / "examples" / f"{name}.toml")
    other = cfg.load(preset="pilot", path=ROOT / "examples" / f"{base}.toml")
    a, b = _flat(config), _flat(other)
    return config, {k: a.get(k) for k in a.keys() | b.keys() if a.get(k) != b.get(k)}


def _starts_as(config: dict, shipped: str, spec=None) -> bool:
    """Whether ``config`` started from src/tombo/shipped/``shipped`` (``--init``) starts as
    that controller: the same genome."""
    import numpy as np

    from tombo.train import initial_genome

    init = ROOT / "src" / "tombo" / "shipped" / shipped
    genome, source = initial_genome({**config, "init": str(init)},
                                    cfg.network_spec(config) if spec is None else spec)
    return np.array_equal(genome, source["genome"])


def test_the_refine_pilot_config_is_the_blind_one_with_hover_legs_and_the_spin_cost():
    # examples/pilot_refine.toml (docs/flight-paths.md): pilot_no_altitude.toml with the path
    # ahead, a quarter of the legs hovering and the spin cost, nothing else changed; it starts
    # from the shipped blind pilot as that pilot itself (the same inputs, both blind)
    refine, differs = _example_against("pilot_refine", "pilot_no_altitude")
    assert differs == {
        "network.observations": "airspeed_path_ahead", "task.path_hover": 0.25,
        "task.w_spin": 50.0}  # (spin_scale 1 rad/s, written there, is the default)
    assert _starts_as(refine, "pilot_blind.npz")


def test_the_hold_pilot_config_is_the_refine_one_with_hover_legs_that_hold():
    # examples/pilot_hold.toml (docs/flight-paths.md): pilot_refine.toml with the random paths
    # stopping at their hover legs and start, nothing else changed
    hold, differs = _example_against("pilot_hold", "pilot_refine")
    assert differs == {"task.path_stops": True}
    # and it starts from pilot_refine.npz (that config's seed 0) as that pilot itself
    assert _starts_as(hold, "pilot_refine.npz")


def test_the_fast_pilot_config_is_the_refine_one_with_fast_paths_and_the_fast_trim():
    # examples/pilot_fast.toml (docs/flight-paths.md): pilot_refine.toml with legs up to 3 m/s
    # and bench/forward_trim.py's level 3 m/s trim scheduled by the forward airspeed, nothing
    # else changed; it starts from the shipped pilot (the same genome: the schedule adds no
    # weight, and at rest the two command the same)
    fast, differs = _example_against("pilot_fast", "pilot_refine")
    assert set(differs) == {
        "task.path_speed", "network.fast_trim", "network.fast_hind_trim"}  # fast_speed: 3
    assert tuple(fast["task"]["path_speed"]) == (0.5, 3.0)
    spec = cfg.network_spec(fast)
    assert spec.fast_speed == 3.0 and spec.fast_trim[0] == pytest.approx(27.0756)
    assert _starts_as(fast, "pilot_refine.npz", spec)
