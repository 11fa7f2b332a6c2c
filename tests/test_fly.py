"""``tombo fly``: a controller along a path, with tiny controllers and short paths (fast): the
start, the metrics recomputed from the recorded flight, the planned path in the exports, what
each kind of controller is flown as, and the bad inputs (exit 2, nothing written)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tombo import config as cfg
from tombo import paths, runs
from tombo.cli import main
from tombo.export.gltf import gltf_document
from tombo.trajectory import Trajectory

PATH = "t,x,y,z\n0,0,0,10\n0.5,0.2,0.1,10\n1,0.4,0.3,10.1\n"  # ~0.45 m/s


def _controller(path, preset, **overrides):
    config = cfg.load(preset, overrides={"network.hidden": 2, **overrides})
    genome = np.random.default_rng(0).normal(0.0, 0.3, cfg.network_spec(config).size)
    runs.save_controller(path, genome, cfg.dumps(config), fitness=0.0, generation=0)
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    root = tmp_path_factory.mktemp("fly")
    (root / "path.csv").write_text(PATH)
    return {"root": root, "path": root / "path.csv",
            "pilot": _controller(root / "pilot.npz", "pilot"),
            "station": _controller(root / "station.npz", "station"),
            "hover": _controller(root / "hover.npz", "robust"),
            "seed": _controller(root / "seed.npz", "paper-12")}


def _fly(capsys, *args):
    code = main(["fly", *map(str, args), "--json"])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if code == 0 else None), out.err


def test_a_pilot_flies_the_path_and_the_metrics_are_the_flights(inputs, capsys, tmp_path):
    out = tmp_path / "flight.npz"
    code, report, _ = _fly(capsys, inputs["pilot"], "--path", inputs["path"], "-o", out,
                           "--frame-dt", "0.01")
    assert code == 0
    assert report["flown_as"] == "a path pilot" and report["duration_s"] == 1.0
    traj = Trajectory.load(out)
    path = paths.load(inputs["path"])
    # the start: the path's first point, level, heading along the path, at rest
    np.testing.assert_allclose(traj.body_pos[0, 0], path.start, atol=1e-9)
    w, x, y, z = traj.body_quat[0, 0]
    assert 2 * np.arctan2(z, w) == pytest.approx(path.heading(), abs=1e-9)
    assert abs(x) < 1e-9 and abs(y) < 1e-9
    # path_rmse_m / path_max_m: the distance from the path's point at the same time
    airborne = traj.time[1:] <= report["airtime_s"] + 1e-9
    d = np.linalg.norm(traj.body_pos[1:, 0] - path.at(traj.time[1:])[0], axis=1)[airborne]
    assert report["path_rmse_m"] == pytest.approx(np.sqrt(np.mean(d * d)), rel=1e-9)
    assert report["path_max_m"] == pytest.approx(d.max(), rel=1e-9)
    for key in ("airtime_s", "upside_down_fraction", "command_limit_fraction"):
        assert 0.0 <= report[key] <= (1.0 if key != "airtime_s" else 1.0 + 1e-9)
    assert traj.meta["planned_path"]["name"] == str(inputs["path"])


def test_the_glb_shows_the_path_beside_the_flight(inputs, capsys, tmp_path):
    out = tmp_path / "flight.glb"
    code, report, _ = _fly(capsys, inputs["pilot"], "--path", inputs["path"], "-o", out,
                           "--duration", "0.5")
    assert code == 0 and out.stat().st_size > 0 and report["duration_s"] == 0.5
    npz = tmp_path / "flight.npz"
    assert main(["fly", str(inputs["pilot"]), "--path", str(inputs["path"]), "-o", str(npz),
                 "--duration", "0.5", "--quiet"]) == 0
    doc, _ = gltf_document(Trajectory.load(npz))
    names = [n["name"] for n in doc["nodes"]]
    assert "planned_path" in names and "flight_path" in names
    node = names.index("planned_path")
    assert node in doc["scenes"][0]["nodes"]
    mesh = doc["meshes"][doc["nodes"][node]["mesh"]]["primitives"][0]
    acc = doc["accessors"][mesh["attributes"]["POSITION"]]
    assert mesh["mode"] == 3  # LINE_STRIP
    # the whole path (the flight was shorter), as tombo.paths interpolates it, y up
    planned = Trajectory.load(npz).meta["planned_path"]
    t, points = np.array(planned["t"]), np.array(planned["points"])
    assert t[0] == 0.0 and t[-1] == 1.0 and acc["count"] == len(t)
    path = paths.load(inputs["path"])
    np.testing.assert_allclose(points, path.at(t)[0], atol=1e-6)
    y_up = np.stack([points[:, 0], points[:, 2], -points[:, 1]], axis=1)
    np.testing.assert_allclose(acc["min"], y_up.min(axis=0), atol=1e-6)
    np.testing.assert_allclose(acc["max"], y_up.max(axis=0), atol=1e-6)


def test_the_page_shows_the_path(inputs, tmp_path):
    from tombo.export import ExportError
    from tombo.export.web import three_dir

    try:
        three_dir()
    except ExportError:
        pytest.skip("three.js is not installed (make setup)")
    page = tmp_path / "page.html"
    assert main(["fly", str(inputs["pilot"]), "--path", str(inputs["path"]), "-o", str(page),
                 "--duration", "0.2", "--quiet"]) == 0
    text = page.read_text()
    assert "planned_path" in text and "plannedMaterial" in text


def test_what_each_controller_is_flown_as(inputs, capsys, tmp_path):
    code, report, _ = _fly(capsys, inputs["station"], "--path", inputs["path"], "-o",
                           tmp_path / "s.npz", "--duration", "0.2", "--wind", "1,0,0",
                           "--turbulence", "wind")
    assert code == 0
    assert report["flown_as"].startswith("a station keeper") and "fed forward" in \
        report["flown_as"]  # (the station preset steers)
    assert report["wind"]["steady"] == [1.0, 0.0, 0.0] and report["wind"]["turbulence"] == "wind"
    code, report, _ = _fly(capsys, inputs["hover"], "--path", inputs["path"], "-o",
                           tmp_path / "h.npz", "--duration", "0.2", "--turbulence", "none")
    assert code == 0 and report["flown_as"].startswith("a hover controller, steered")
    code, _, err = _fly(capsys, inputs["seed"], "--path", inputs["path"], "-o",
                        tmp_path / "x.npz")
    assert code == 2 and "cannot follow a path" in err and "--preset pilot" in err
    assert not (tmp_path / "x.npz").exists()


@pytest.mark.parametrize("path_text, args, message", [
    ("t,x,y,z\n0,0,0,10\n1,1,zero,10\n", (), "line 3"),
    ("t,x,y,z\n0,0,0,10\n1,3,0,10\n", (), "line 2 to line 3: 3 m/s, faster than 1.5 m/s"),
    ("t,x,y,z\n0,0,0,10\n1,3,0,10\n", ("--max-speed", "2"), "faster than 2 m/s (--max-speed)"),
    ("t,x,y,z\n0,0,0,10\n0.004,0,0,10\n", (), "at least one control step"),
    (PATH, ("-o", "flight.txt"), "must end in .npz or .glb"),
    (PATH, ("--frame-dt", "0.0007"), "--frame-dt must be a whole number"),
])
def test_bad_input_is_exit_2_before_any_work(inputs, capsys, tmp_path, path_text, args,
                                             message):
    (tmp_path / "p.csv").write_text(path_text)
    out = tmp_path / "flight.npz"
    extra = list(args)
    if "-o" in extra:
        extra[1] = str(tmp_path / extra[1])
    else:
        extra += ["-o", str(out)]
    code = main(["fly", str(inputs["pilot"]), "--path", str(tmp_path / "p.csv"), *extra])
    err = capsys.readouterr().err
    assert code == 2 and message in err, err
    assert len(err.strip().splitlines()) <= 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv"]  # nothing written


def test_a_missing_pilot_or_path_is_named(inputs, capsys, tmp_path):
    assert main(["fly", str(tmp_path / "none"), "--path", str(inputs["path"]), "-o",
                 str(tmp_path / "f.npz")]) == 2
    assert "none" in capsys.readouterr().err
    assert main(["fly", str(inputs["pilot"]), "--path", str(tmp_path / "no.json"), "-o",
                 str(tmp_path / "f.npz")]) == 2
    err = capsys.readouterr().err
    assert "path file" in err and "no.json not found" in err
    assert not (tmp_path / "f.npz").exists()


def test_train_preset_pilot_gives_a_pilot_that_tombo_fly_flies(inputs, capsys, tmp_path):
    run = tmp_path / "run"
    assert main(["train", "--preset", "pilot", "--generations", "1", "--population", "4",
                 "--episode-seconds", "0.2", "--set", "episode.validation_seconds=0.2",
                 "--set", "network.hidden=2", "--out", str(run), "--quiet"]) == 0
    config = cfg.load(path=run / "config.toml")
    assert config["task"]["name"] == "path" and config["model"]["flyer"] == "anax"
    capsys.readouterr()
    code, report, _ = _fly(capsys, run, "--path", inputs["path"], "-o", tmp_path / "f.npz",
                           "--duration", "0.2")
    assert code == 0 and report["flown_as"] == "a path pilot"


def test_the_shipped_pilot_flies_the_example_paths(capsys, tmp_path):
    """src/tombo/shipped/pilot.npz (trained by tombo train --preset pilot from
    shipped/pilot_refine.npz, the commands in shipped/README.md) flies examples/eight.csv and
    helix.csv as a path pilot: the files load (checksum, config), the paths are the closed
    forms they claim, and the pilot stays up (the first pilot shipped fell from the eight at
    this drag seed)."""
    from importlib import resources
    from pathlib import Path

    pilot = resources.files("tombo") / "shipped" / "pilot.npz"
    examples = Path(__file__).resolve().parents[1] / "examples"
    # trained with examples/pilot_hold.toml (shipped/README.md)
    trained = cfg.loads(runs.load_controller(pilot)["config_toml"])
    hold = cfg.load(preset="pilot", path=examples / "pilot_hold.toml")
    for section, key in (("task", "path_hover"), ("task", "path_stops"), ("task", "w_spin"),
                         ("network", "observations"), ("network", "altitude_scale"),
                         ("task", "path_speed")):
        assert trained[section][key] == hold[section][key]
    assert trained["task"]["path_stops"] is True
    for name, made in (("eight.csv", paths.figure_eight()), ("helix.csv", paths.helix())):
        shipped = paths.load(examples / name)
        np.testing.assert_allclose(shipped.points, made.points, atol=1e-6)  # 6 decimals
        # the README's command (drag seed 0, the default): the whole eight, 60 s, stays up
        length = ["--duration", "2"] if name == "helix.csv" else []
        code, report, err = _fly(capsys, pilot, "--path", examples / name, "-o",
                                 tmp_path / f"{name}.npz", *length)
        assert code == 0, err
        assert report["flown_as"] == "a path pilot"
        assert report["airtime_s"] == report["duration_s"] == (2.0 if length else 60.0)
        assert report["upside_down_fraction"] == 0.0


def _shifted(path: paths.FlightPath, dz: float) -> paths.FlightPath:
    return paths.FlightPath(path.t, path.points + [0.0, 0.0, dz], path.name)


def test_a_blind_pilot_flies_a_path_the_same_at_any_altitude():
    """pilot.blind (network.altitude_scale = 0, the altitude input folded into the biases): the
    shipped sighted pilot made blind flies 2 s of the eight raised by 4 m or lowered by 8 m as
    it flies them at 10 m, moved by as much, to rounding (the physics sees no altitude in still
    air, the network no longer either); as trained, it sees the altitude and flies another."""
    from importlib import resources

    from tombo import pilot
    from tombo.wind import WindConfig

    shipped = resources.files("tombo") / "shipped"
    sighted = pilot.prepare(shipped / "pilot_sighted.npz")
    blind = pilot.blind(sighted)
    assert blind.config["network"]["altitude_scale"] == 0.0 and pilot.blind(blind) is blind
    assert sighted.config["network"]["altitude_scale"] == 0.1  # not changed in place
    # the shipped blind pilot is this one (shipped/README.md: made by scripts/blind_pilot.py)
    np.testing.assert_array_equal(pilot.prepare(shipped / "pilot_blind.npz").genome,
                                  blind.genome)
    # the networks: blind at any altitude commands what the sighted one commands at 10 m
    from tombo.controllers.ann import MLP

    ranges = np.tile([0.0, 1.0], (4, 6, 1))  # the anax: six commands per wing
    nets = [MLP.from_genomes(p.genome[None], cfg.network_spec(p.config), ranges)
            for p in (sighted, blind)]
    obs = np.random.default_rng(5).normal(0.0, 0.5, (6, nets[0].spec.inputs))
    obs[:, 4] = 10.0
    at_10 = nets[0](obs)
    for z in (2.0, 10.0, 16.0):
        obs[:, 4] = z
        np.testing.assert_allclose(nets[1](obs), at_10, rtol=0.0, atol=1e-12)
    assert np.abs(nets[0](obs) - at_10).max() > 1e-3  # sighted, at 16 m
    eight = paths.figure_eight(seconds=2.0)

    def flown(ready, dz):
        _, traj = pilot.fly(ready, _shifted(eight, dz), seed=3, wind=WindConfig())
        return traj.qpos[:, :3] - [0.0, 0.0, dz]

    at_10 = flown(blind, 0.0)
    for dz in (4.0, -8.0):
        np.testing.assert_allclose(flown(blind, dz), at_10, rtol=0.0, atol=1e-9)
    assert np.abs(flown(sighted, 4.0) - flown(sighted, 0.0)).max() > 0.05


def test_blind_pilot_script_writes_a_controller_tombo_fly_flies(capsys, tmp_path, inputs):
    """scripts/blind_pilot.py: the controller file it writes is the pilot moved onto altitude
    scale 0 (genome as pilot.blind's, where it came from in its meta), and tombo fly flies it;
    a controller that is not a path pilot, one already blind, or an output that is not a .npz
    is refused with exit 2 and nothing written."""
    import importlib.util
    from pathlib import Path

    from tombo import pilot

    script = Path(__file__).resolve().parents[1] / "scripts" / "blind_pilot.py"
    spec = importlib.util.spec_from_file_location("blind_pilot", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "blind.npz"
    assert module.main([str(inputs["pilot"]), str(out)]) == 0
    assert "blind to its altitude (held at 10 m)" in capsys.readouterr().out
    made = runs.load_controller(out)
    config = cfg.loads(made["config_toml"])
    assert config["network"]["altitude_scale"] == 0.0
    np.testing.assert_array_equal(made["genome"],
                                  pilot.blind(pilot.prepare(inputs["pilot"])).genome)
    assert made["meta"]["blind_from"] == str(inputs["pilot"])
    assert made["meta"]["blind_altitude_m"] == 10.0
    code, report, err = _fly(capsys, out, "--path", inputs["path"], "-o", tmp_path / "f.npz",
                             "--duration", "0.2")
    assert code == 0, err
    assert report["flown_as"] == "a path pilot"
    (tmp_path / "corrupt.npz").write_bytes(b"not a zip")
    for source, target, why in ((inputs["station"], "a.npz", "not a path set"),
                                (out, "b.npz", "does not see its altitude already"),
                                (inputs["pilot"], "c.glb", "a controller file is a .npz"),
                                (tmp_path / "missing.npz", "d.npz", "missing.npz"),
                                (tmp_path / "corrupt.npz", "e.npz", "corrupt.npz")):
        with pytest.raises(SystemExit) as e:
            module.main([str(source), str(tmp_path / target)])
        err = capsys.readouterr().err
        assert e.value.code == 2 and why in err and len(err.strip().splitlines()) <= 2, err
        assert not (tmp_path / target).exists()
    before = out.read_bytes()  # the pilot itself as the output: refused, left as it was
    with pytest.raises(SystemExit) as e:
        module.main([str(out), str(out)])
    assert e.value.code == 2 and out.read_bytes() == before


def test_a_moving_start_has_the_paths_velocity_and_the_same_pose():
    """pilot.start_state(moving=True): the path's first point, level, along its heading, as at
    rest, with the path's velocity at its start (bench/pilot_speed.py --moving)."""
    from tombo import pilot
    from tombo.model import ModelConfig, build_model

    model = build_model(ModelConfig(flyer="anax"))
    path = paths.straight((1.0, 2.0, 10.0), 3.0, np.radians(30.0), 5.0, climb=0.2)
    rest_q, rest_v = pilot.start_state(model, path)
    q, v = pilot.start_state(model, path, moving=True)
    np.testing.assert_array_equal(q, rest_q)
    assert not rest_v.any() and not v[0, 3:].any()
    np.testing.assert_allclose(v[0, :3], [3.0 * np.cos(np.radians(30.0)),
                                          3.0 * np.sin(np.radians(30.0)), 0.2], atol=1e-9)
