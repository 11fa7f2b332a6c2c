"""tombo.visuals: the dragonfly's looks are drawn only. With them the physics is bit-identical
(mass, inertia, air in both point modes, contacts, the touch latch), tombo.air skips drawn-only
geoms and keeps its random keys, and every export draws them (trajectory, glTF, video)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import tombo.air  # noqa: F401  (the engine plugins)
from tombo.air import AirConfig
from tombo.model import ModelConfig, build_model, build_model_and_xml
from tombo.visuals import PHYSICAL_GROUP, PREFIX, VISUAL_GROUP, drawn_only

FLYERS = ("seed", "anax")
PHYSICAL = ("thorax", "head", "abdomen", "fore_left", "fore_right", "hind_left", "hind_right")
# the mass properties and everything compiled from them
MASS_KEYS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_subtreemass",
             "body_invweight0", "dof_invweight0", "dof_damping", "dof_armature")


def _pair(flyer: str, **kw) -> tuple[mujoco.MjModel, mujoco.MjModel]:
    """The simulated model and the drawn one (with the looks), as MuJoCo compiles them."""
    config = ModelConfig(flyer=flyer, **kw)
    return build_model(config), build_model(config, looks=True)


@pytest.mark.parametrize("flyer", FLYERS)
def test_the_simulation_is_bare_and_the_drawing_has_the_looks(flyer):
    model, xml = build_model_and_xml(ModelConfig(flyer=flyer))
    assert not drawn_only(model).any() and model.ngeom == 8          # 7 boxes/sphere + floor
    drawn = mujoco.MjSpec.from_string(xml).compile()
    assert drawn_only(drawn).sum() > 100
    assert (drawn.nq, drawn.nbody) == (model.nq, model.nbody)
    bare = build_model_and_xml(ModelConfig(flyer=flyer, visuals=False))[1]
    assert not drawn_only(mujoco.MjSpec.from_string(bare).compile()).any()
    assert not drawn_only(build_model(ModelConfig(flyer=flyer, visuals=False), looks=True)).any()


@pytest.mark.parametrize("flyer", FLYERS)
def test_the_looks_are_drawn_only_and_weigh_nothing(flyer):
    bare, looks = _pair(flyer)
    names = [looks.geom(g).name for g in range(looks.ngeom)]
    added = [g for g, n in enumerate(names) if n.startswith(PREFIX)]
    assert len(added) > 100 and looks.ngeom == bare.ngeom + len(added)
    assert np.array_equal(np.flatnonzero(drawn_only(looks)), added)
    assert not drawn_only(bare).any()
    for g in added:
        assert looks.geom_group[g] == VISUAL_GROUP and looks.geom_contype[g] == 0 and \
            looks.geom_conaffinity[g] == 0
    # the physical geoms: the same shapes, moved to group 3 (MuJoCo's viewer hides it)
    for name in PHYSICAL:
        a, b = bare.geom(name), looks.geom(name)
        assert (a.group, b.group) == (0, PHYSICAL_GROUP)
        for key in ("type", "size", "pos", "quat", "contype", "conaffinity", "solref",
                    "friction", "priority", "margin"):
            assert np.array_equal(getattr(a, key), getattr(b, key)), (name, key)
    for key in MASS_KEYS:
        assert np.array_equal(getattr(bare, key), getattr(looks, key)), key
    # the same wing geometry for the muscle budget, the same plugin config
    assert [bare.plugin_attr.tobytes()] == [looks.plugin_attr.tobytes()]
    # the looks cover the body: they reach from the head to the tail and out to the wing tips
    data = mujoco.MjData(looks)
    mujoco.mj_kinematics(looks, data)
    look_x = data.geom_xpos[added]
    box = [looks.geom(n).id for n in PHYSICAL]
    assert look_x[:, 0].max() > data.geom_xpos[box, 0].max()
    assert look_x[:, 0].min() < data.geom_xpos[looks.geom("abdomen").id, 0]
    assert np.abs(look_x[:, 1]).max() > 0.8 * np.abs(data.geom_xpos[box, 1]).max() * 2


def _fly(model: mujoco.MjModel, steps: int) -> tuple[np.ndarray, ...]:
    """A constant mid-range command from the start keyframe, low enough to land: qpos, qvel,
    the plugins' state (the wings' oscillators, work and touch latch), the most contacts."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.ctrl[:] = model.actuator_ctrlrange.mean(axis=1)
    most = 0
    for _ in range(steps):
        mujoco.mj_step(model, data)
        most = max(most, data.ncon)
    return data.qpos.copy(), data.qvel.copy(), data.plugin_state.copy(), most


@pytest.mark.parametrize("mode", ["uniform", "random"])
@pytest.mark.parametrize("flyer", FLYERS)
def test_the_physics_is_bit_identical_with_the_looks(flyer, mode):
    # 0.75 s from 5 cm: strokes in the air, then the landing (contacts and the touch latch)
    bare, looks = _pair(flyer, start_altitude=0.05, air=AirConfig(mode=mode))
    a, b = _fly(bare, 1500), _fly(looks, 1500)
    assert a[3] > 0                                    # it did land
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    assert np.all(np.isfinite(a[0]))


def _air_scene(extra: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(f"""
<mujoco><option density="0" viscosity="0" gravity="0 0 0"/>
  <extension><plugin plugin="tombo.air"><instance name="air">
    <config key="mode" value="random"/><config key="seed" value="11"/>
  </instance></plugin></extension>
  <worldbody><body name="b" pos="0 0 1"><freejoint/>
    {extra}
    <geom name="plate" type="box" size="0.05 0.02 0.002" mass="0.001"/>
  </body>
  <body name="c" pos="1 0 1"><freejoint/><geom name="ball" size="0.01" mass="0.001"/></body>
  </worldbody></mujoco>""")


def _passive(model: mujoco.MjModel) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qvel[:] = [0.5, -1.0, 2.0, 3.0, -1.0, 0.5, -1.0, 0.2, 0.3, 1.0, 2.0, -3.0]
    out = []
    for _ in range(3):  # three steps: three draws of the random points
        mujoco.mj_step(model, data)
        out.append(data.qfrc_passive.copy())
    return np.array(out)


def test_tombo_air_skips_drawn_only_geoms_and_keeps_its_random_keys():
    drawn = ('<geom type="box" size="0.03 0.03 0.03" group="2" contype="0" conaffinity="0" '
             'mass="0"/><geom type="sphere" size="0.04" group="2" contype="0" conaffinity="0" '
             'mass="0"/>')
    bare = _passive(_air_scene(""))
    assert np.abs(bare).min(axis=0).max() > 0          # the air acts on the plate and ball
    # drawn-only geoms ahead of both air geoms: no air on them, the same random points
    assert np.array_equal(_passive(_air_scene(drawn)), bare)
    # the same geoms in group 0 (or colliding) meet the air: the forces change
    for other in (drawn.replace('group="2"', 'group="0"'),
                  drawn.replace('contype="0"', 'contype="1"')):
        assert not np.allclose(_passive(_air_scene(other)), bare)


def test_a_drawn_only_geom_is_no_wing():
    scene = """
<mujoco><option density="0" viscosity="0"/>
  <extension><plugin plugin="tombo.air"><instance name="air">
    <config key="wings" value="w"/></instance></plugin></extension>
  <worldbody><body><freejoint/><geom name="w" type="box" size="0.01 0.05 0.001" group="2"
    contype="0" conaffinity="0" mass="0.001"/></body></worldbody></mujoco>"""
    with pytest.raises(ValueError, match="'w'.*drawn only"):
        mujoco.MjModel.from_xml_string(scene)


def test_visuals_is_a_model_key():
    from tombo import config as cfg

    assert cfg.model_config(cfg.load()).visuals is True
    assert cfg.model_config(cfg.load(overrides={"model.visuals": False})).visuals is False
    with pytest.raises(cfg.ConfigError, match="model.visuals"):
        cfg.load(overrides={"model.visuals": "no"})
    with pytest.raises(ValueError, match="visuals must be true or false"):
        ModelConfig(visuals="no")


# ----------------------------------------------------------------------------- exports


@pytest.fixture(scope="module")
def anax_flight():
    from tombo import sim, wings

    model, xml = build_model_and_xml(ModelConfig(flyer="anax"))
    evaluator = sim.Evaluator(model, 1, threads=1, model_xml=xml)
    controller = wings.constant(model, 26.5, 0.7, 0.0, 0.6, 0.6, 0.0)
    return evaluator.run(controller, 0.05, seed=1, record=[0], frame_dt=0.005).trajectories[0]


def test_the_trajectory_and_the_glb_carry_the_looks(anax_flight, tmp_path):
    from tombo.export import gltf
    from tombo.trajectory import Trajectory

    traj = anax_flight
    assert set(traj.geom_type) == {"ellipsoid", "capsule"}      # the boxes are not drawn
    names = traj.materials()
    assert all(n.startswith(PREFIX) for n in names)
    traj.save(tmp_path / "f.npz")
    back = Trajectory.load(tmp_path / "f.npz")
    assert np.array_equal(back.materials(), names)
    doc = _glb_json(gltf.gltf_bytes(traj))
    materials = {m["name"]: m for m in doc["materials"]}
    membrane = materials[f"{PREFIX}membrane"]
    assert membrane["alphaMode"] == "BLEND" and membrane["doubleSided"]
    assert 0 < membrane["pbrMetallicRoughness"]["baseColorFactor"][3] < 0.5
    assert "alphaMode" not in materials[f"{PREFIX}abdomen"]
    # one node per geom; left and right share meshes
    nbody = len(traj.body_names)
    kids = [c for n in doc["nodes"][:nbody] for c in n.get("children", [])]
    assert len(kids) == len(traj.geom_type)
    assert len(doc["meshes"]) - 1 < 0.75 * len(kids)          # (the path is a mesh too)


def _glb_json(data: bytes) -> dict:
    import json
    import struct

    (n,) = struct.unpack("<I", data[12:16])
    return json.loads(data[20:20 + n])


def test_capsule_and_ellipsoid_meshes_lie_on_their_surfaces():
    from tombo.export.gltf import capsule_mesh, ellipsoid_mesh

    pos, nrm, idx = capsule_mesh(0.01, 0.03, 8, 12)
    # distance from the segment z in [-h, h] on the axis is the radius
    nearest = np.c_[np.zeros((len(pos), 2)), np.clip(pos[:, 2], -0.03, 0.03)]
    np.testing.assert_allclose(np.linalg.norm(pos - nearest, axis=1), 0.01, rtol=1e-12)
    np.testing.assert_allclose(nrm, (pos - nearest) / 0.01, atol=1e-12)
    assert pos[:, 2].max() == pytest.approx(0.04) and pos[:, 2].min() == pytest.approx(-0.04)
    assert idx.max() < len(pos) and len(idx) % 3 == 0
    half = np.array([0.03, 0.01, 0.002])
    pos, nrm, _ = ellipsoid_mesh(half)
    np.testing.assert_allclose(np.sum((pos / half) ** 2, axis=1), 1.0, rtol=1e-12)
    gradient = pos / half**2
    gradient /= np.linalg.norm(gradient, axis=1, keepdims=True)
    np.testing.assert_allclose(nrm, gradient, atol=1e-12)


@pytest.mark.slow  # (draws with OpenGL: make test runs it, make test-fast skips it)
def test_the_video_shows_the_looks(anax_flight, tmp_path):
    from conftest import needs_gl
    from test_export import read_png
    from tombo.export.video import render

    needs_gl()
    import dataclasses

    bare_model, bare_xml = build_model_and_xml(ModelConfig(flyer="anax", visuals=False))
    bare = dataclasses.replace(anax_flight, model_xml=bare_xml)
    kw = dict(width=240, height=180, progress=False, path=False, at=0.02)
    looks = read_png(render(anax_flight, tmp_path / "a.png", **kw).read_bytes()).astype(int)
    boxes = read_png(render(bare, tmp_path / "b.png", **kw).read_bytes()).astype(int)

    def blue(image):  # the abdomen's blue (0.12, 0.42, 0.85); the boxes' (0.15, 0.35, 0.55)
        return int(np.sum(image[..., 2] - image[..., 0] > 140))

    print("blue pixels", blue(looks), blue(boxes))
    assert blue(looks) > 20 and blue(boxes) == 0
