"""Model health: every scene compiles, steps under random thrust without MuJoCo
warnings, names every element, and the shipped XML agrees with lfmujoco.params."""

import itertools

import mujoco
import numpy as np
import pytest

from lfmujoco.params import MINERVA, PAYLOAD, WATER
from lfmujoco.scene import MODELS_DIR, build_scene
from lfmujoco.sim import Simulation

SCENES = list(itertools.product([1, 2, 3], [False, True], [False, True]))
NAMED = [
    mujoco.mjtObj.mjOBJ_BODY,
    mujoco.mjtObj.mjOBJ_JOINT,
    mujoco.mjtObj.mjOBJ_GEOM,
    mujoco.mjtObj.mjOBJ_SITE,
    mujoco.mjtObj.mjOBJ_CAMERA,
    mujoco.mjtObj.mjOBJ_LIGHT,
    mujoco.mjtObj.mjOBJ_ACTUATOR,
    mujoco.mjtObj.mjOBJ_SENSOR,
    mujoco.mjtObj.mjOBJ_TENDON,
    mujoco.mjtObj.mjOBJ_PAIR,
    mujoco.mjtObj.mjOBJ_MATERIAL,
    mujoco.mjtObj.mjOBJ_TEXTURE,
]
COUNTS = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_CAMERA: "ncam",
    mujoco.mjtObj.mjOBJ_LIGHT: "nlight",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
    mujoco.mjtObj.mjOBJ_SENSOR: "nsensor",
    mujoco.mjtObj.mjOBJ_TENDON: "ntendon",
    mujoco.mjtObj.mjOBJ_PAIR: "npair",
    mujoco.mjtObj.mjOBJ_MATERIAL: "nmat",
    mujoco.mjtObj.mjOBJ_TEXTURE: "ntex",
}


@pytest.mark.parametrize("n_hulls,payload,contacts", SCENES)
def test_scene_steps_10s_under_random_thrust_without_warnings(n_hulls, payload, contacts):
    scene = build_scene(n_hulls, payload=payload, hull_contacts=contacts)
    rng = np.random.default_rng(0)
    with Simulation(scene) as sim:
        sim.reset()
        for _ in range(100):  # 10 s in 0.1 s control periods
            for hull in scene.hulls:
                sim.set_thrust(hull, rng.uniform(-300, 300, 5))
            sim.step(10)
        warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(sim.data.warning)}
        assert all(n == 0 for n in warnings.values()), warnings
        assert np.all(np.isfinite(sim.data.qpos)) and np.all(np.isfinite(sim.data.qvel))
        for hull in scene.hulls:
            assert np.all(np.isfinite(sim.hull_state(hull).position))


@pytest.mark.parametrize("n_hulls,payload,contacts", SCENES)
def test_every_element_is_named(n_hulls, payload, contacts):
    model = build_scene(n_hulls, payload=payload, hull_contacts=contacts).model
    for obj in NAMED:
        for i in range(getattr(model, COUNTS[obj])):
            if obj == mujoco.mjtObj.mjOBJ_BODY and i == 0:
                continue  # the world body
            assert mujoco.mj_id2name(model, obj, i), f"unnamed {obj.name} #{i}"


def test_names_carry_the_attach_prefixes():
    model = build_scene(2, payload=True).model
    names = {model.body(i).name for i in range(model.nbody)}
    assert {"leader/hull", "follower/hull", "payload/container"} <= names
    assert [model.actuator(i).name for i in range(5)] == [f"leader/thruster{i}" for i in range(1, 6)]
    assert model.sensor("cable_follower_tension").type == mujoco.mjtSensor.mjSENS_TENDONLIMITFRC
    assert model.vis.global_.offwidth >= 1280 and model.vis.global_.offheight >= 720
    assert {model.camera(i).name for i in range(model.ncam)} >= {"tracking", "top"}


def test_shipped_minerva_xml_matches_params():
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "minerva.xml"))
    hull = model.body("hull")
    assert hull.mass[0] == pytest.approx(MINERVA.rigid_mass + MINERVA.added_mass[0])
    np.testing.assert_allclose(hull.inertia, MINERVA.folded_inertia)
    np.testing.assert_allclose(hull.ipos, 0.0)  # CO = COG
    np.testing.assert_allclose(model.geom("hull_collision").size * 2, MINERVA.hull_size)
    for i, thruster in enumerate(MINERVA.thrusters, start=1):
        site = model.site(f"thruster{i}")
        np.testing.assert_allclose(site.pos, thruster.position)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, site.quat)
        np.testing.assert_allclose(mat.reshape(3, 3)[:, 2], thruster.direction, atol=1e-8)
        np.testing.assert_allclose(model.actuator(f"thruster{i}").ctrlrange, [-300, 300])
    np.testing.assert_allclose(model.site("cob").pos, [0, 0, MINERVA.cob_above_cog])
    np.testing.assert_allclose(model.site("cable").pos, [0, 0, -MINERVA.hull_size[2] / 2])


def test_shipped_payload_xml_matches_params():
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "payload.xml"))
    body = model.body("container")
    dry = PAYLOAD.dry_mass(WATER)
    assert body.mass[0] == pytest.approx(dry + PAYLOAD.added_mass(WATER), rel=1e-6)
    np.testing.assert_allclose(body.ipos, [0, 0, -PAYLOAD.cog_below_cob])
    np.testing.assert_allclose(body.inertia, dry * PAYLOAD.side**2 / 6, rtol=1e-5)
    np.testing.assert_allclose(model.geom("box").size, PAYLOAD.side / 2)
    for i in range(2):
        np.testing.assert_allclose(model.site(f"padeye{i}").pos, [0, 0, PAYLOAD.side / 2])


def test_same_seed_same_trajectory():
    def run(seed):
        scene = build_scene(2, payload=True)
        rng = np.random.default_rng(seed)
        with Simulation(scene) as sim:
            sim.reset()
            for _ in range(20):
                for hull in scene.hulls:
                    sim.set_thrust(hull, rng.uniform(-300, 300, 5))
                sim.step(10)
            return sim.data.qpos.copy()

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def _contacts(scene, pos_a, pos_b):
    """Contact pairs (geom names) with the leader at pos_a and the second body at pos_b."""
    with Simulation(scene) as sim:
        sim.reset()
        sim.set_pose("leader", pos_a)
        other = scene.hulls[1] if len(scene.hulls) > 1 else "payload"
        sim.set_pose(other, pos_b)
        if scene.payload and other != "payload":
            sim.set_pose("payload", [0.0, 5.0, -3.0])  # out of the way
        m, d = sim.model, sim.data
        return {
            tuple(sorted((m.geom(d.contact.geom1[i]).name, m.geom(d.contact.geom2[i]).name)))
            for i in range(d.ncon)
        }


def test_hull_hull_contact_is_switchable():
    overlap = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    on = _contacts(build_scene(2, payload=False, hull_contacts=True), *overlap)
    off = _contacts(build_scene(2, payload=False, hull_contacts=False), *overlap)
    assert ("follower/hull_collision", "leader/hull_collision") in on
    assert not off


def test_payload_touches_hulls_and_hulls_touch_the_seabed():
    scene = build_scene(1, payload=True)
    hits = _contacts(scene, [0.0, 0.0, 0.0], [0.0, 0.0, -0.5])  # payload box into the hull
    assert ("leader/hull_collision", "payload/box") in hits
    with Simulation(build_scene(1, payload=False)) as sim:
        sim.reset()
        sim.set_pose("leader", [0.0, 0.0, -19.7])  # hull bottom 0.1 m into the seabed
        names = {sim.model.geom(sim.data.contact.geom1[i]).name for i in range(sim.data.ncon)}
        names |= {sim.model.geom(sim.data.contact.geom2[i]).name for i in range(sim.data.ncon)}
        assert {"seabed", "leader/hull_collision"} <= names
