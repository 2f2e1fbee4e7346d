"""The scene (lfmujoco/scene.py), the model's health: every scene compiles, steps under
random thrust without MuJoCo warnings, names every element, carries the sourced numbers,
has its clearances and contacts, and each seed's scene is a model of its own (formerly
tests/physics/test_scene.py; a run in a batch against the same run alone is in test_sim.py).

The vehicle numbers are written out here from their sources (models/README.md), not
read from lfmujoco.params, so a changed parameter object cannot make the model and
its test agree with each other and disagree with the sources:

- [Mo15] S. M. Mo (2015) NTNU thesis: rigid mass 460 kg, inertia 105.26, 104.02,
  50.31 kg m^2, added mass 293, 302, 326, 52, 52, 57, linear damping 29, 41, 254,
  34, 59, 45, quadratic damping 292, 584, 635, 84, 148, 100, COB 0.27 m above COG,
  water 1025 kg/m^3, g = 9.807 m/s^2.
- [Paper] Table 1 thruster positions, toe angle sigma = 10 deg, +-300 N limit;
  Table 2 spacing 4.24 m; Sec. 5 cables at 45 deg.
- [DNV10] cube C_A = 0.67, C_D = 1.05; our 0.5 m, 10 cm bottom-heavy container.
"""

import itertools
import math

import mujoco
import numpy as np
import pytest

from lfmujoco.scenario import load_scenario
from lfmujoco.scene import HYDRO_USER, MODELS_DIR, build_scene, scene_for
from lfmujoco.sim import Simulation

SIGMA = math.radians(10.0)  # toe angle [Paper Sec. 2.3]
TABLE1 = [(0.17, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, -0.2, 0.0), (-0.54, 0.3, 0.0), (-0.54, -0.3, 0.0)]  # m
DIRECTIONS = [(0, 1, 0), (0, 0, 1), (0, 0, 1), (math.cos(SIGMA), -math.sin(SIGMA), 0),
              (math.cos(SIGMA), math.sin(SIGMA), 0)]  # eq. (15) columns
G = 9.807  # m/s^2 [Mo15]
RHO = 1025.0  # kg/m^3 [Mo15]
# The payload: a 0.5 m neutral cube, C_A = 0.67 [DNV10]
PAYLOAD_DRY = RHO * 0.5**3  # 128.125 kg
PAYLOAD_ADDED = 0.67 * PAYLOAD_DRY  # 85.84375 kg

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


def _warnings(data) -> dict:
    return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}


@pytest.mark.parametrize("n_hulls,payload,contacts", SCENES)
def test_scene_steps_10s_under_random_thrust_without_warnings(n_hulls, payload, contacts):
    # Three runs in one batch, each with its own random thrust.
    scene = build_scene(n_hulls, payload=payload, hull_contacts=contacts)
    rng = np.random.default_rng(0)
    with Simulation(scene, n_runs=3) as sim:
        sim.reset()
        for _ in range(100):  # 10 s in 0.1 s control periods
            sim.set_thrust(None, rng.uniform(-300, 300, (3, n_hulls, 5)))
            sim.step(10)
        np.testing.assert_allclose(sim.time, 10.0, atol=1e-9)
        assert sim.divergence() == [None, None, None]
        for run in range(3):
            data = sim.data(run)
            assert not _warnings(data), (run, _warnings(data))
            assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
        states = sim.hull_states()
        assert states.position.shape == (3, n_hulls, 3) and np.all(np.isfinite(states.position))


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
    for name in ("clearance_payload_leader", "clearance_payload_follower", "clearance_leader_follower"):
        assert model.sensor(name).type == mujoco.mjtSensor.mjSENS_GEOMDIST, name
    assert model.vis.global_.offwidth >= 1280 and model.vis.global_.offheight >= 720
    assert {model.camera(i).name for i in range(model.ncam)} >= {"tracking", "top"}
    three = build_scene(3, payload=True).model
    assert {f"{h}/hull" for h in ("leader", "follower1", "follower2")} <= {three.body(i).name for i in range(three.nbody)}
    assert three.sensor("clearance_follower1_follower2").type == mujoco.mjtSensor.mjSENS_GEOMDIST


def test_defaults_are_the_paper_pair_in_a_column_with_the_payload_below():
    scene = build_scene()
    m = scene.model
    assert scene.hulls == ("leader", "follower") and scene.payload
    assert scene.hull_contacts and m.npair == 1 and scene.coriolis == "full"
    assert m.opt.timestep == 0.01 and m.nu == 10
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -G])
    np.testing.assert_allclose(m.opt.wind, 0.0)
    # Table 2: 4.24 m apart, leader at the origin, follower behind; the payload under
    # the midpoint, its cables at 45 deg: 2.12 m across and 2.12 m down, 2.12 sqrt 2 long.
    np.testing.assert_allclose(scene.geometry.stations, [[0, 0, 0], [-4.24, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(scene.geometry.payload_centre, [-2.12, 0.0], atol=1e-12)
    assert scene.geometry.drop == pytest.approx(2.12, abs=1e-12)
    np.testing.assert_allclose(scene.cable_lengths, [2.12 * math.sqrt(2)] * 2, rtol=1e-12)
    assert scene.cable_lengths[0] == pytest.approx(2.998, abs=5e-4)
    np.testing.assert_allclose(m.tendon_range, [[0, 2.12 * math.sqrt(2)]] * 2, rtol=1e-12)
    with Simulation(scene) as sim:
        sim.reset()
        np.testing.assert_allclose(sim.hull_state("leader").position, [[0, 0, 0]], atol=1e-12)
        np.testing.assert_allclose(sim.hull_state("follower").position, [[-4.24, 0, 0]], atol=1e-12)
        # payload top 2.12 m below the hull bottoms (0.40 m under the CO), centre 0.25 m lower
        np.testing.assert_allclose(sim.body_state("payload").position, [[-2.12, 0, -0.40 - 2.12 - 0.25]],
                                   atol=1e-9)
        np.testing.assert_allclose(sim.current, [[0, 0, 0]])
        np.testing.assert_array_equal(sim.time, [0.0])


def test_three_hull_column_hangs_the_payload_below_the_middle_hull():
    # Stations 0, -4.24, -8.48 m; the farthest cables at 45 deg give a 4.24 m drop, so
    # the middle cable hangs straight down, 4.24 m, and the outer ones are 4.24 sqrt 2.
    g = build_scene(3).geometry
    np.testing.assert_allclose(g.stations[:, 0], [0.0, -4.24, -8.48], atol=1e-12)
    np.testing.assert_allclose(g.payload_centre, [-4.24, 0.0], atol=1e-12)
    assert g.drop == pytest.approx(4.24, abs=1e-12)
    np.testing.assert_allclose(g.cable_lengths, [4.24 * math.sqrt(2), 4.24, 4.24 * math.sqrt(2)], rtol=1e-12)


def test_hull_colours_are_the_shared_palette():
    from lfmujoco.colours import hull_rgba

    m = build_scene(3, payload=False).model
    np.testing.assert_allclose(m.geom("leader/hull_frame").rgba, [1.0, 0.5, 0.05, 1.0], rtol=1e-6)  # orange
    np.testing.assert_allclose(m.geom("follower1/hull_frame").rgba, [0.1, 0.55, 1.0, 1.0], rtol=1e-6)  # blue
    for i, h in enumerate(("leader", "follower1", "follower2")):
        np.testing.assert_allclose(m.geom(f"{h}/hull_frame").rgba, hull_rgba(i), rtol=1e-6)


def _check_minerva(model, prefix=""):
    hull = model.body(f"{prefix}hull")
    assert hull.mass[0] == pytest.approx(460.0 + 293.0)  # rigid + the smallest added mass, folded
    np.testing.assert_allclose(hull.inertia, [105.26 + 52, 104.02 + 52, 50.31 + 57], rtol=1e-12)
    np.testing.assert_allclose(hull.ipos, 0.0)  # CO = COG [Paper Sec. 2.2]
    np.testing.assert_allclose(model.geom(f"{prefix}hull_collision").size * 2, [1.44, 0.82, 0.80])
    for i in range(5):
        site = model.site(f"{prefix}thruster{i + 1}")
        np.testing.assert_allclose(site.pos, TABLE1[i], atol=1e-12)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, site.quat)
        np.testing.assert_allclose(mat.reshape(3, 3)[:, 2], DIRECTIONS[i], atol=1e-8)
        np.testing.assert_allclose(model.actuator(f"{prefix}thruster{i + 1}").ctrlrange, [-300, 300])
    np.testing.assert_allclose(model.site(f"{prefix}cob").pos, [0, 0, 0.27])
    np.testing.assert_allclose(model.site(f"{prefix}cable").pos, [0, 0, -0.40])


def test_shipped_minerva_xml_carries_the_sourced_numbers():
    _check_minerva(mujoco.MjModel.from_xml_path(str(MODELS_DIR / "vehicles" / "minerva" / "vehicle.xml")))


def test_built_scene_carries_the_sourced_numbers():
    m = build_scene(2, payload=True).model
    for hull in ("leader", "follower"):
        _check_minerva(m, f"{hull}/")
    box = m.body("payload/container")
    assert box.mass[0] == pytest.approx(PAYLOAD_DRY + PAYLOAD_ADDED, rel=1e-12)  # 213.97 kg
    np.testing.assert_allclose(box.ipos, [0, 0, -0.1])
    np.testing.assert_allclose(box.inertia, PAYLOAD_DRY * 0.5**2 / 6, rtol=1e-12)


def test_hydrodynamic_user_data_carries_the_sourced_numbers():
    m = build_scene(2, payload=True).model
    u = m.body_user[m.body("leader/hull").id]
    assert u[HYDRO_USER["dry_mass"]] == 460.0
    assert u[HYDRO_USER["buoyancy"]] == pytest.approx(460.0 * G, rel=1e-12)  # neutral
    np.testing.assert_allclose(u[HYDRO_USER["cob"]], [0, 0, 0.27])
    np.testing.assert_allclose(u[HYDRO_USER["linear_damping"]], [29, 41, 254, 34, 59, 45])
    np.testing.assert_allclose(u[HYDRO_USER["quadratic_damping"]], [292, 584, 635, 84, 148, 100])
    np.testing.assert_allclose(u[HYDRO_USER["added_mass"]], [293, 302, 326])
    assert u[HYDRO_USER["folded_added_mass"]] == 293.0
    assert u[HYDRO_USER["coriolis"]] == 1.0  # "full" by default
    p = m.body_user[m.body("payload/container").id]
    assert p[HYDRO_USER["dry_mass"]] == pytest.approx(PAYLOAD_DRY)
    assert p[HYDRO_USER["buoyancy"]] == pytest.approx(PAYLOAD_DRY * G)  # neutral: B = rho g a^3
    quad = 0.5 * RHO * 1.05 * 0.5**2  # 134.53 N s^2/m^2
    rot = RHO * 1.05 * 0.5**5 / 16  # 2.10 N m s^2 (strip theory)
    np.testing.assert_allclose(p[HYDRO_USER["quadratic_damping"]], [quad] * 3 + [rot] * 3, rtol=1e-12)
    np.testing.assert_allclose(p[HYDRO_USER["linear_damping"]], 0.01 * np.array([quad] * 3 + [rot] * 3), rtol=1e-12)
    np.testing.assert_allclose(p[HYDRO_USER["added_mass"]], [PAYLOAD_ADDED] * 3)
    paper = build_scene(1, payload=False, coriolis="paper").model
    assert paper.body_user[paper.body("leader/hull").id][HYDRO_USER["coriolis"]] == 0.0


def test_shipped_payload_xml_carries_the_sourced_numbers():
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "payload.xml"))
    body = model.body("container")
    assert body.mass[0] == pytest.approx(PAYLOAD_DRY + PAYLOAD_ADDED, rel=1e-6)
    np.testing.assert_allclose(body.ipos, [0, 0, -0.1])
    np.testing.assert_allclose(body.inertia, PAYLOAD_DRY * 0.5**2 / 6, rtol=1e-5)
    np.testing.assert_allclose(model.geom("box").size, 0.25)
    for i in range(2):
        np.testing.assert_allclose(model.site(f"padeye{i}").pos, [0, 0, 0.25])


def test_clearances_at_reset_and_at_the_control_period_boundaries():
    # At reset: payload box (top at -2.52 m, its near edge 1.15 m beyond each hull's
    # end) to the hull's bottom edge, sqrt(1.15^2 + 2.12^2); hull to hull 4.24 - 1.44.
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        np.testing.assert_allclose(sim.payload_clearances(), [[math.hypot(1.15, 2.12)] * 2], rtol=1e-9)
        np.testing.assert_allclose(sim.hull_clearances(), [[4.24 - 1.44]], rtol=1e-9)
        assert sim.hull_pairs == (("leader", "follower"),)
        # The follower closes in at 0.5 m/s; after each whole control period (0.1 s) the
        # reading is the true gap between the boxes then: 4.24 - 1.44 - distance travelled.
        sim.set_pose("follower", [-4.24, 0, 0], velocity=[0.5, 0, 0, 0, 0, 0])
        for _ in range(3):
            sim.step(10)
            gap = -1.44 - sim.qpos("follower")[0, 0]
            np.testing.assert_allclose(sim.hull_clearances(), [[gap]], rtol=1e-9)
        assert gap < 2.8 - 0.1  # it really moved


def test_clearance_read_within_the_first_control_period_is_not_a_false_contact():
    # A reading taken before the first control-period boundary (here after one
    # physics step) must be the reset value or the true gap, never 0 m ("touching").
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        sim.step(1)
        hull = sim.hull_clearances()[0, 0]
        pay = sim.payload_clearances()[0]
        assert hull == pytest.approx(2.8, abs=1e-3), (
            f"hull_clearances() reads {hull} m one step after reset (true gap 2.8 m): the distance sensor "
            "has not been computed yet and its zero is returned")
        np.testing.assert_allclose(pay, math.hypot(1.15, 2.12), atol=1e-3,
                                   err_msg="payload_clearances() one step after reset")


def _contacts(scene, pos_a, pos_b):
    """Contact pairs (geom names) with the leader at pos_a and the second body at pos_b."""
    with Simulation(scene) as sim:
        sim.reset()
        sim.set_pose("leader", pos_a)
        other = scene.hulls[1] if len(scene.hulls) > 1 else "payload"
        sim.set_pose(other, pos_b)
        if scene.payload and other != "payload":
            sim.set_pose("payload", [0.0, 5.0, -3.0])  # out of the way
        m, d = sim.model, sim.data(0)
        return {
            tuple(sorted((m.geom(d.contact.geom1[i]).name, m.geom(d.contact.geom2[i]).name)))
            for i in range(d.ncon)
        }


def test_hull_hull_contact_is_switchable():
    # Hull boxes 1.44 m long: 1.43 m apart they overlap by 1 cm, 1.45 m apart they do not.
    on = _contacts(build_scene(2, payload=False, hull_contacts=True), [0.0, 0.0, 0.0], [-1.43, 0.0, 0.0])
    off = _contacts(build_scene(2, payload=False, hull_contacts=False), [0.0, 0.0, 0.0], [-1.43, 0.0, 0.0])
    apart = _contacts(build_scene(2, payload=False, hull_contacts=True), [0.0, 0.0, 0.0], [-1.45, 0.0, 0.0])
    assert ("follower/hull_collision", "leader/hull_collision") in on
    assert not off
    assert ("follower/hull_collision", "leader/hull_collision") not in apart


def test_payload_touches_hulls_and_hulls_touch_the_seabed():
    scene = build_scene(1, payload=True)
    # hull bottom at -0.40 m, box top at z + 0.25: 1 cm into the hull at z = -0.64
    hits = _contacts(scene, [0.0, 0.0, 0.0], [0.0, 0.0, -0.64])
    assert ("leader/hull_collision", "payload/box") in hits
    with Simulation(build_scene(1, payload=False)) as sim:
        sim.reset()
        sim.set_pose("leader", [0.0, 0.0, -19.7])  # hull bottom 0.1 m into the seabed at -20 m
        d = sim.data(0)
        names = {sim.model.geom(d.contact.geom1[i]).name for i in range(d.ncon)}
        names |= {sim.model.geom(d.contact.geom2[i]).name for i in range(d.ncon)}
        assert {"seabed", "leader/hull_collision"} <= names


def test_derived_quantities_from_the_sourced_numbers():
    import dataclasses

    from lfmujoco.params import MINERVA, PAYLOAD, WATER

    # eq. (7)-(8): M = M_RB + M_A on surge, sway, yaw [Mo15]
    np.testing.assert_allclose(MINERVA.planar_mass, [460 + 293, 460 + 302, 50.31 + 57])
    np.testing.assert_allclose(MINERVA.planar_linear_damping, [29, 41, 45])
    np.testing.assert_allclose(MINERVA.planar_quadratic_damping, [292, 584, 100])
    # the isotropic part of the added mass is folded into the body; the rest is applied
    assert MINERVA.folded_mass == 460 + 293
    np.testing.assert_allclose(MINERVA.added_mass_remainder, [0, 302 - 293, 326 - 293])
    np.testing.assert_allclose(MINERVA.folded_inertia, [105.26 + 52, 104.02 + 52, 50.31 + 57])
    # the payload: neutral at 0; 3 % heavy is B = 0.97 W with B = rho a^3 g fixed by the volume
    assert PAYLOAD.dry_mass(WATER) == pytest.approx(RHO * 0.5**3)
    heavy = dataclasses.replace(PAYLOAD, net_buoyancy_fraction=-0.03)
    net_kg = heavy.dry_mass(WATER) - RHO * 0.5**3
    assert net_kg == pytest.approx(3.963, abs=1e-3) and net_kg * G == pytest.approx(38.86, abs=0.01)
    assert PAYLOAD.added_mass(WATER) == pytest.approx(PAYLOAD_ADDED)


def test_scenes_are_shared_between_seeds_but_each_model_is_its_own():
    sc = load_scenario("current")
    a, b = scene_for(sc), scene_for(sc.replace(seed=99, leader=sc.leader.model_copy(update={"kp": (1.0, 1.0, 1.0)})))
    assert a.model is not b.model
    a.model.opt.gravity[:] = 0.0  # a user's change to one run's model
    assert b.model.opt.gravity[2] < 0 and scene_for(sc).model.opt.gravity[2] < 0
    heavier = scene_for(sc.replace(payload=sc.payload.model_copy(update={"net_buoyancy_fraction": -0.2})))
    assert not np.array_equal(heavier.model.body_mass, b.model.body_mass) or \
        not np.array_equal(heavier.model.body_user, b.model.body_user)
