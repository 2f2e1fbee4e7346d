"""The payload's and cables' sourced parameters, pinned through the physics they make.

Each number is written out here from its source (models/README.md says which), not read
from lfmujoco.params or the scenario schema, and the scene is the one a scenario file
builds (``scene_for(load_scenario(...))``), so a changed default anywhere on that path
(params.py, scenario.py's schema, the scenario's TOML, scene.py) moves a force that is
checked against a hand computation:

- the static restoring moment of a tilted payload: dry weight at the COG 0.1 m below the
  COB [Ours, README], ``rho g a^3 x 0.1 x sin(theta)``;
- its net weight: neutral by the schema's default [Paper Sec. 5], 3 % heavy as every
  shipped scenario has it (docs/payload.md), from rho = 1025 kg/m^3 [Mo15] and a = 0.5 m [Ours];
- its added mass C_A = 0.67 rho a^3 [DNV-RP-H103, cube] from the acceleration a known push gives;
- its drag C_D = 1.05 face-on [DNV-RP-H103] in translation (0.5 rho C_D a^2 u|u|) and,
  by strip theory, rotation (rho C_D a^5 / 16 r|r|), plus the linear term 0.01 x that [Ours];
- the cables: 3 m at 45 deg [Paper Sec. 5, Table 2], each carrying half the net weight over cos 45 deg.
"""

import math

import mujoco
import numpy as np
import pytest

from lfmujoco.hydro import Hydrodynamics
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import scene_for
from lfmujoco.sim import Simulation

RHO, G = 1025.0, 9.807  # kg/m^3, m/s^2 [Mo15]
A = 0.5  # m, the cube's side [Ours]
BG = 0.1  # m, COG below COB [Ours]
C_A, C_D = 0.67, 1.05  # [DNV-RP-H103]: cube added-mass coefficient (volume a^3), face-on drag (area a^2)
DISPLACED = RHO * A**3  # 128.125 kg
DRY = DISPLACED / 0.97  # kg: the shipped scenarios' payload is 3 % heavy, B = 0.97 W (docs/payload.md)
NET = RHO * G * A**3 - DRY * G  # N, B - W = -38.86 N


class _Payload:
    """One payload of a scenario's scene, free of its cables, at a pose and velocity."""

    def __init__(self, sc):
        self.model = scene_for(sc).model
        self.data = mujoco.MjData(self.model)
        body = self.model.body("payload/container")
        jnt = body.jntadr[0]
        self.q, self.v = self.model.jnt_qposadr[jnt], self.model.jnt_dofadr[jnt]

    def forces(self, quat=(1.0, 0.0, 0.0, 0.0), velocity=np.zeros(6), push=np.zeros(6)):
        """(generalized force on the payload's 6 dofs less gravity's bias, its accelerations)."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        # 1 m above where it hangs: every cable shorter than its 3 m, so slack
        d.qpos[self.q:self.q + 3] = [-2.12, 0.0, -0.40 - 1.0 - A / 2]
        d.qpos[self.q + 3:self.q + 7] = quat
        d.qvel[self.v:self.v + 6] = velocity
        d.xfrc_applied[self.model.body("payload/container").id] = push
        with Hydrodynamics():
            mujoco.mj_forward(self.model, d)
        dofs = slice(self.v, self.v + 6)
        assert not np.any(d.qfrc_constraint[dofs]), "a cable or a contact touches the payload"
        return d.qfrc_passive[dofs] - d.qfrc_bias[dofs], d.qacc[dofs].copy()


@pytest.fixture(scope="module")
def nominal():
    return _Payload(load_scenario("nominal"))


@pytest.mark.parametrize("theta", [0.1, 0.3, -0.2])
def test_a_tilted_payload_is_righted_by_its_ballast(nominal, theta):
    # Buoyancy acts at the COB (the body's origin), the dry weight W at the COG 0.1 m below:
    # tilted by theta about x, the weight's arm is 0.1 sin(theta), M_x = -W 0.1 sin(theta) about
    # the COB (129.6 N m/rad for small angles). The added mass weighs nothing.
    quat = [math.cos(theta / 2), math.sin(theta / 2), 0.0, 0.0]
    f, _ = nominal.forces(quat=quat)
    assert f[3] == pytest.approx(-DRY * G * BG * math.sin(theta), rel=1e-9)
    np.testing.assert_allclose(f[[4, 5]], 0.0, atol=1e-9)
    np.testing.assert_allclose(f[:3], [0.0, 0.0, NET], rtol=1e-9, atol=1e-9)  # vertical at any tilt


def test_the_payload_s_net_weight_sinks_it_at_its_rate(nominal):
    # B - W = rho g a^3 (1 - 1 / 0.97) = -38.86 N on the dry plus added mass rho a^3 (1 / 0.97 + 0.67):
    # -0.178 m/s^2
    f, acc = nominal.forces()
    np.testing.assert_allclose(f, [0.0, 0.0, NET, 0.0, 0.0, 0.0], rtol=1e-9, atol=1e-9)
    assert acc[2] == pytest.approx(NET / (DRY + C_A * DISPLACED), rel=1e-9)


def test_by_the_schema_s_default_the_payload_is_neutral(tmp_path):
    # nominal.toml less its net_buoyancy_fraction line: the schema's default, neutral [Paper Sec. 5]
    from lfmujoco.scenario import SCENARIO_DIR

    text = (SCENARIO_DIR / "nominal.toml").read_text()
    lines = [line for line in text.splitlines() if not line.startswith("net_buoyancy_fraction")]
    assert len(lines) == len(text.splitlines()) - 1
    (tmp_path / "neutral.toml").write_text("\n".join(lines))
    f, acc = _Payload(load_scenario(tmp_path / "neutral.toml")).forces()
    np.testing.assert_allclose(f, 0.0, atol=1e-9)
    np.testing.assert_allclose(acc, 0.0, atol=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_the_added_mass_is_dnv_s_for_a_cube(nominal, axis):
    # 100 N more on the payload at rest: a = F / (m_dry + C_A rho a^3) = 100 / 217.9 m/s^2 more on every axis
    push = np.zeros(6)
    push[axis] = 100.0
    _, acc = nominal.forces(push=push)
    _, rest = nominal.forces()
    assert acc[axis] - rest[axis] == pytest.approx(100.0 / (DRY + C_A * DISPLACED), rel=1e-9)


@pytest.mark.parametrize("axis, speed", [(0, 0.5), (1, -0.3), (2, 0.4)])
def test_translational_drag_is_dnv_s_face_on_cube(nominal, axis, speed):
    # X = -(D_L u + D_Q u|u|), D_Q = 0.5 rho C_D a^2 = 134.5 N s^2/m^2, D_L = 0.01 D_Q (0.1 x 0.1 m/s)
    vel = np.zeros(6)
    vel[axis] = speed
    f, _ = nominal.forces(velocity=vel)
    f -= nominal.forces()[0]  # less the net weight
    d_q = 0.5 * RHO * C_D * A**2
    assert f[axis] == pytest.approx(-(0.01 * d_q * speed + d_q * speed * abs(speed)), rel=1e-9)


def test_rotational_drag_is_strip_theory_over_the_side_faces(nominal):
    # Spinning at r about z, a side face's strip at y moves normal to itself at r y: its force
    # 0.5 rho C_D a (r y)^2 dy at arm |y|; over y in [-a/2, a/2] that is rho C_D a^5 r^2 / 64,
    # and four faces give D_Q,rot = rho C_D a^5 / 16 = 2.10 N m s^2; D_L,rot = 0.01 D_Q,rot
    r = 0.4
    f, _ = nominal.forces(velocity=np.array([0.0, 0.0, 0.0, 0.0, 0.0, r]))
    d_q = RHO * C_D * A**5 / 16
    assert f[5] == pytest.approx(-(0.01 * d_q * r + d_q * r * abs(r)), rel=1e-9)


def test_the_heavy_payload_hangs_on_two_cables_at_45_degrees():
    # The payload 3 % heavy: 38.86 N net on two cables at 45 deg from the vertical, each
    # T = 38.86 / (2 cos 45) = 27.5 N, 3 m long (2.12 sqrt 2 = 2.998 m) [Paper Sec. 5]. The hulls
    # are held where they are: each one's vertical thrusters (2, 3) carry T cos 45 between them,
    # and its horizontal ones (4, 5, toed in by 10 deg) pull T sin 45 away from the payload.
    sc = load_scenario("nominal")
    scene = scene_for(sc)
    np.testing.assert_allclose(scene.geometry.cable_lengths, [2.12 * math.sqrt(2)] * 2, rtol=1e-12)
    t = -NET / (2 * math.cos(math.radians(45.0)))
    up, out = t * math.cos(math.radians(45.0)) / 2, t * math.sin(math.radians(45.0)) / (2 * math.cos(math.radians(10.0)))
    hold = np.array([[[0.0, up, up, out, out], [0.0, up, up, -out, -out]]])  # leader ahead, follower behind
    with Simulation(scene) as sim:
        sim.reset(depth=sc.depth.depth)
        sim.set_thrust(None, hold)
        sim.step(100)
        tension = []
        for _ in range(140):  # the payload bobs on its cables by a few % for seconds: average 7 s
            sim.step(5)
            tension.append(sim.cable_tensions()[0])
        vec = sim.cable_vectors()[0]  # (2, 3) padeye -> hull, m
    np.testing.assert_allclose(np.mean(tension, axis=0), t, rtol=0.005)
    angle = np.degrees(np.arctan2(np.hypot(vec[:, 0], vec[:, 1]), vec[:, 2]))
    np.testing.assert_allclose(angle, 45.0, atol=0.2)
    stretch = np.linalg.norm(vec, axis=1) - 2.12 * math.sqrt(2)
    # the rope (docs/payload.md): EA = 452 kN over 2.998 m is 150.8 kN/m, so 27.5 N stretches it 0.18 mm
    np.testing.assert_allclose(stretch, t / (452e3 / (2.12 * math.sqrt(2))), rtol=0.05)
